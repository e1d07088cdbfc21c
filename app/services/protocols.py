"""A study's protocol, where it comes from and what it assigns: the bundled protocols or a
file, and each enrolled participant's counterbalanced plan."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from app import storage
from study_protocol import Protocol, assign, bundled_protocols


def protocol_text(name_or_path: str) -> tuple[str, str]:
    """(protocol name, YAML text) of a bundled protocol (``default``, ``short``) or a file."""
    if name_or_path in bundled_protocols():
        text = resources.files("study_protocol").joinpath("protocols", f"{name_or_path}.yaml").read_text()
        return name_or_path, text
    path = Path(name_or_path)
    try:
        return path.stem, path.read_text()
    except OSError as exc:
        raise FileNotFoundError(f"protocol {name_or_path!r} is neither a bundled protocol "
                                f"({', '.join(bundled_protocols())}) nor a readable file: {exc}") from exc


def condition_plan(protocol: Protocol, enrolment_index: int) -> storage.ConditionPlan:
    """The counterbalanced order (and labels) for the ``enrolment_index``-th participant."""
    a = assign(protocol, enrolment_index)
    return storage.ConditionPlan(condition_order=a.order, method=a.method, latin_square_row=a.row,
                                 seed=a.seed, labels=[protocol.condition(c).label for c in a.order])
