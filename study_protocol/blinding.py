"""Single-blind labels: a label a participant sees must not give away the action map.

Names are compared as sequences of lower-case words, so ``"Method NOAH"``,
``"method-noah"`` and ``"AE (Loss)"`` all match, while ``"Method A"`` does not
match ``ae``.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from pathlib import PurePosixPath

#: The paper's variant ids and names (docs/design.md section 1) and words that describe a
#: variant. ``study_protocol`` cannot import ``models``, so they are listed here.
REVEALING_NAMES: tuple[str, ...] = (
    "scl", "ae", "ae_loss", "noah", "noah_loss",
    "SCL", "AE", "AE (Loss)", "NOAH", "NOAH (Loss)",
    "linear", "nonlinear", "autoencoder", "hypernetwork",
)

_WORD = re.compile(r"[a-z0-9]+")


def words(text: str) -> tuple[str, ...]:
    """The lower-case alphanumeric words of ``text``: ``"AE (Loss)"`` -> ``("ae", "loss")``."""
    return tuple(_WORD.findall(text.lower()))


def map_name(reference: str) -> str:
    """The name a map reference gives away: its last path part without suffix.

    ``"maps/noah"`` -> ``"noah"``, ``"../maps/scl.map"`` -> ``"scl"``, ``"noah"`` -> ``"noah"``.
    """
    return PurePosixPath(reference.replace("\\", "/")).stem


def revealed_name(label: str, names: Iterable[str]) -> str | None:
    """The longest of ``names`` whose words occur, in a row, among the words of ``label``."""
    label_words = words(label)
    for name in sorted(names, key=lambda n: len(words(n)), reverse=True):
        name_words = words(name)
        n = len(name_words)
        if n and any(label_words[i:i + n] == name_words for i in range(len(label_words) - n + 1)):
            return name
    return None
