"""Join the parts of an offline grid run in pieces (a task and variant per ``eval`` run,
over several sittings) into one Table I, Fig. 4 and Fig. 5, as if run at once.

Each part is the ``--json`` file of an ``eval regression``, ``eval linearity`` or
``eval simteleop`` run. Parts of one experiment must share every setting that
changes a result (preprocessing, epochs, seeds, k, the Lipschitz bound, each
variant's sizes, the linearity axis and norms, the simulated user and its norms); a part that differs,
or a task and variant given twice, is refused with the files named.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from analysis.offline.figures import VARIANTS as VARIANT_ORDER
from analysis.offline.regression import table_of_logs
from models.errors import DataError

KINDS = ("regression", "linearity", "simteleop")
#: config keys that say what a part covers or where it ran, not how: they may differ
_WHERE = {"data", "tasks", "variants", "maps", "study_maps", "sizes"}


@dataclass
class Merged:
    """One experiment's joined parts: ``tasks[task][variant]`` as its ``--json`` has them."""

    kind: str
    config: dict
    tasks: dict[str, dict[str, dict]] = field(default_factory=dict)
    study_maps: dict[str, dict] = field(default_factory=dict)
    files: list[str] = field(default_factory=list)


def kind_of(payload: dict, path: str) -> str:
    """Which experiment wrote ``payload``: by the settings only that experiment records."""
    config = payload.get("config")
    if not isinstance(config, dict) or not isinstance(payload.get("tasks"), dict):
        raise DataError(f"{path}: not the --json of an eval run (no 'config' and 'tasks')")
    if "axis" in config:
        return "linearity"
    if "sampling" in config:
        return "simteleop"
    return "regression"


def _how(config: dict) -> dict:
    return {k: v for k, v in config.items() if k not in _WHERE}


def merge_parts(paths: list[str | Path]) -> dict[str, Merged]:
    """The parts at ``paths`` joined per experiment, ``{kind: Merged}``."""
    merged: dict[str, Merged] = {}
    owner: dict[tuple[str, str, str], tuple[int, str]] = {}  # (kind, task, variant) -> the part that gave it
    for index, path in enumerate(map(str, paths)):
        try:
            payload = json.loads(Path(path).read_text())
        except (OSError, ValueError) as exc:
            raise DataError(f"{path}: cannot read it as JSON: {exc}") from exc
        kind = kind_of(payload, path)
        config = payload["config"]
        if not payload["tasks"]:  # saved study maps alone (eval linearity --study-maps, no --data)
            m = merged.setdefault(kind, Merged(kind, {**_how(config), "sizes": {}}))
            for key in ("axis", "norms"):  # what its curves are drawn over
                if m.files and config.get(key) != m.config.get(key):
                    raise DataError(f"{path}: its {key} {config.get(key)!r} is not {m.files[0]}'s "
                                    f"{m.config.get(key)!r}")
            m.study_maps.update(payload.get("study_maps") or {})
            m.files.append(path)
            continue
        m = merged.setdefault(kind, Merged(kind, {**_how(config), "sizes": {}}))
        if _how(config) != _how(m.config):
            differ = sorted(k for k in {*_how(config), *_how(m.config)} if _how(config).get(k) != m.config.get(k))
            raise DataError(f"{path}: its {kind} settings differ from {m.files[0]}'s in {', '.join(differ)}; "
                            "parts of one table must be run with the same settings")
        for variant, sizes in (config.get("sizes") or {}).items():
            if m.config["sizes"].setdefault(variant, sizes) != sizes:
                raise DataError(f"{path}: {variant}'s sizes {sizes} differ from those of an earlier part "
                                f"({m.config['sizes'][variant]})")
        for task, per in payload["tasks"].items():
            for variant, cell in per.items():
                first = owner.setdefault((kind, task, variant), (index, path))
                if first[0] != index:
                    raise DataError(f"{path}: {task} / {variant} is in {first[1]} already; give each part once")
                m.tasks.setdefault(task, {})[variant] = cell
        m.study_maps.update(payload.get("study_maps") or {})
        m.files.append(path)
    for m in merged.values():
        m.tasks = {t: dict(sorted(per.items(), key=lambda kv: _variant_rank(kv[0])))
                   for t, per in sorted(m.tasks.items())}
    return merged


def _variant_rank(variant: str) -> tuple[int, str]:
    return (VARIANT_ORDER.index(variant) if variant in VARIANT_ORDER else len(VARIANT_ORDER), variant)


def regression_of(m: Merged) -> dict:
    """Table I of joined regression parts: Tukey's HSD is redone across every variant of a task."""
    return table_of_logs({task: {v: cell["log10_mse_per_seed"] for v, cell in per.items()}
                          for task, per in m.tasks.items()})


def missing(m: Merged, tasks: list[str], variants: list[str]) -> list[str]:
    """``task / variant`` of the grid ``tasks`` x ``variants`` that no part gave."""
    return [f"{t} / {v}" for t in tasks for v in variants if v not in m.tasks.get(t, {})]
