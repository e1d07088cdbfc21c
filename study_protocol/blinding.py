"""Single-blind labels: a label a participant sees must not give away the action map.

A label is compared with each name by its skeleton, what it looks like (NFKD, the ASCII
look-alikes of the Unicode confusables from ``confusable-homoglyphs``, lower case, digits
for letters), and as words: a run of its whole words that spells a name gives it away
(``"N O A H"``, ``"n0ah"``), while ``"Method A"`` matches nothing.
The rules with their examples: docs/design.md section 1.3 and "study_protocol/blinding.py".
"""

from __future__ import annotations

import re
import unicodedata
from collections.abc import Iterable
from functools import lru_cache
from pathlib import PurePosixPath

from confusable_homoglyphs import confusables

#: The paper's variant ids and names (docs/design.md section 1) and words that describe a
#: variant. ``study_protocol`` cannot import ``models``, so they are listed here.
REVEALING_NAMES: tuple[str, ...] = (
    "scl", "ae", "ae_loss", "noah", "noah_loss",
    "SCL", "AE", "AE (Loss)", "NOAH", "NOAH (Loss)",
    "linear", "nonlinear", "autoencoder", "hypernetwork",
)

_WORD = re.compile(r"[^\W_]+")  # letters and digits of any script
# digits read as the letters they stand for; i and l are one letter (1, l, I, i look alike)
_AS_LETTERS = str.maketrans("0134578i", "oleastbl")


@lru_cache(maxsize=4096)
def _ascii_look_alike(char: str) -> str:
    """The ASCII letter or digit ``char`` looks like (Cyrillic ``А`` -> ``A``), else ``char``."""
    if char.isascii() or not char.isalnum():
        return char
    found = confusables.is_confusable(char, greedy=True, preferred_aliases=["latin"]) or []
    for entry in found:
        for glyph in entry["homoglyphs"]:
            if glyph["c"].isascii() and glyph["c"].isalnum():
                return glyph["c"]
    return char


def skeleton(text: str) -> str:
    """What ``text`` looks like, lower case: compatibility forms folded, accents dropped,
    non-ASCII letters replaced by their ASCII look-alikes (``"ＮОАН"`` -> ``"noah"``)."""
    decomposed = unicodedata.normalize("NFKD", text)
    return "".join(_ascii_look_alike(c) for c in decomposed if not unicodedata.combining(c)).lower()


def look_alike_words(text: str) -> tuple[str, ...]:
    """The words of :func:`skeleton` of ``text``: ``"Ｍethod  A"`` -> ``("method", "a")``;
    two labels with the same words look the same to a participant."""
    return tuple(_WORD.findall(skeleton(text)))


def words(text: str) -> tuple[str, ...]:
    """The words of ``text`` as names are compared: look-alikes folded, digits read as
    letters: ``"AE (Loss)"`` -> ``("ae", "loss")``, ``"n0ah"`` -> ``("noah",)``."""
    return tuple(w.translate(_AS_LETTERS) for w in look_alike_words(text))


def map_name(reference: str) -> str:
    """The name a map reference gives away: its last path part without suffix.

    ``"maps/noah"`` -> ``"noah"``, ``"../maps/scl.map"`` -> ``"scl"``, ``"noah"`` -> ``"noah"``.
    """
    return PurePosixPath(reference.replace("\\", "/")).stem


def revealed_name(label: str, names: Iterable[str]) -> str | None:
    """The first of ``names`` (longest first) that a run of whole words of ``label``,
    joined, spells, compared by :func:`words`; None if the label names none of them."""
    label_words = words(label)
    for name in sorted(names, key=lambda n: len("".join(words(n))), reverse=True):
        spelled = "".join(words(name))
        if spelled and _spells(label_words, spelled):
            return name
    return None


def _spells(label_words: tuple[str, ...], spelled: str) -> bool:
    for start in range(len(label_words)):
        joined = ""
        for word in label_words[start:]:
            joined += word
            if not spelled.startswith(joined):
                break
            if joined == spelled:
                return True
    return False
