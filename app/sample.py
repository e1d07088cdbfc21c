"""One control step of a running trial: the one definition of a sample, from the live loop
(:mod:`app.live.sampling`) through its sink and the worker's pipe to the storage layer's
writer and the ``samples`` table (:mod:`app.db.models.samples`, whose columns are checked
against :data:`SAMPLE_VALUE_COLUMNS`).

A leaf module (NumPy types only), so that the loop, the storage layer and the database
models can all import it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, NamedTuple, TypeAlias

if TYPE_CHECKING:
    import numpy as np

#: a sample's vector: the loop's fresh array, or any sequence of floats
Vector: TypeAlias = "Sequence[float] | np.ndarray"

#: bits of a sample's ``flags`` (the state after the step)
FLAG_RESETTING, FLAG_GRIPPER_CLOSED, FLAG_STALE_INPUT = 1, 2, 4


class Sample(NamedTuple):
    """One control step of a trial (the trial's id goes beside it: ``sink.append(trial_id,
    sample)``). The loop passes fresh arrays (the receiver may keep them); a sequence is
    unpacked into its columns when stored, its elements converted then."""

    t: float  #: trial time since its start, pauses excluded [s]
    stick: Vector  #: (2,) the stick applied, x, y in [-1, 1] (0 when the input was stale)
    buttons: int  #: presses applied in this step: bit0 gripper, bit1 reset, bit2 mode
    q: Vector  #: (7,) joint positions [rad]
    qd_cmd: Vector  #: (7,) commanded joint velocities [rad/s]
    ee_pos: Vector  #: (3,) end-effector position, world frame [m]
    ee_quat: Vector  #: (4,) end-effector orientation, unit quaternion (w, x, y, z)
    cup_pos: Vector | None  #: (3,) cup position, world frame [m]; None: no simulated cup (a real arm)
    cup_quat: Vector | None  #: (4,) cup orientation, unit quaternion (w, x, y, z); None as cup_pos
    flags: int = 0  #: FLAG_RESETTING | FLAG_GRIPPER_CLOSED | FLAG_STALE_INPUT (input stale or page hidden)
    gripper_m: float | None = None  #: finger opening [m]; demonstration recordings keep it, the table does not


#: each stored field and the names of its columns, in the table's order
_COLUMNS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("t", ("t",)),
    ("stick", ("stick_x", "stick_y")),
    ("buttons", ("buttons",)),
    ("q", tuple(f"q{i}" for i in range(1, 8))),
    ("qd_cmd", tuple(f"qd_cmd{i}" for i in range(1, 8))),
    ("ee_pos", ("ee_x", "ee_y", "ee_z")),
    ("ee_quat", ("ee_qw", "ee_qx", "ee_qy", "ee_qz")),
    ("cup_pos", ("cup_x", "cup_y", "cup_z")),
    ("cup_quat", ("cup_qw", "cup_qx", "cup_qy", "cup_qz")),
    ("flags", ("flags",)),
)
#: the value columns of a stored sample, in the order of a row (after trial_id and seq)
SAMPLE_VALUE_COLUMNS: tuple[str, ...] = tuple(c for _, names in _COLUMNS for c in names)
#: the columns that hold integers (bit masks); every other value column is a float
SAMPLE_INT_COLUMNS = frozenset({"buttons", "flags"})
#: how many values each stored field has: 1 for a scalar
SAMPLE_SIZES: dict[str, int] = {name: len(cols) for name, cols in _COLUMNS}
#: the fields that may be None (then stored as NULL in each of their columns)
SAMPLE_OPTIONAL_FIELDS = frozenset({"cup_pos", "cup_quat"})
#: the columns that may hold NULL
SAMPLE_NULLABLE_COLUMNS = frozenset(c for name, cols in _COLUMNS if name in SAMPLE_OPTIONAL_FIELDS for c in cols)
_NO_CUP_POS, _NO_CUP_QUAT = (None,) * 3, (None,) * 4


def sample_values(sample: Sample) -> tuple[Any, ...]:
    """The stored values of a sample, in :data:`SAMPLE_VALUE_COLUMNS` order (unconverted:
    one tuple built, cheap enough for the loop thread); ValueError saying which field has
    the wrong number of values."""
    s = sample
    cup_pos = _NO_CUP_POS if s.cup_pos is None else s.cup_pos
    cup_quat = _NO_CUP_QUAT if s.cup_quat is None else s.cup_quat
    try:
        row = (s.t, *s.stick, s.buttons, *s.q, *s.qd_cmd, *s.ee_pos, *s.ee_quat, *cup_pos, *cup_quat, s.flags)
    except TypeError:
        row = ()
    if len(row) == len(SAMPLE_VALUE_COLUMNS):
        return row
    for name, size in SAMPLE_SIZES.items():
        value = getattr(s, name)
        if value is None and name in SAMPLE_OPTIONAL_FIELDS:
            continue
        got = 1 if size == 1 else len(value) if hasattr(value, "__len__") else None
        if got != size:
            raise ValueError(f"a sample's {name} has {size} value{'s' if size > 1 else ''}; got "
                             + (f"{got}" if got is not None else f"a {type(value).__name__}"))
    raise ValueError(f"a sample has {len(SAMPLE_VALUE_COLUMNS)} values; got {len(row)}")
