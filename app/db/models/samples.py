"""The time series of every trial: one row per control step (60 Hz), real columns.

Plain rows rather than columnar chunks: a study is small for a database, chunked inserts
are fast on both backends, the export streams rows in key order, and SQL can query every
column. The key (trial_id, seq) makes a retried chunk idempotent. Units: t [s], stick in
[-1, 1], q [rad], qd_cmd [rad/s], positions [m], quaternions (w, x, y, z); buttons and
flags are bit masks. The cup's columns are NULL on a real arm (no simulated cup). The
columns are those of :class:`app.sample.Sample` (checked below).
Why rows, and the units in full: docs/design.md, "app/db/models/samples.py".
"""

from __future__ import annotations

from sqlalchemy import Double, ForeignKey, Index
from sqlalchemy.orm import Mapped, mapped_column

from app.db.base import Base
from app.sample import SAMPLE_INT_COLUMNS, SAMPLE_VALUE_COLUMNS

__all__ = ["SAMPLE_INT_COLUMNS", "SAMPLE_VALUE_COLUMNS", "TrialSample"]

class TrialSample(Base):
    """One sample of a trial's time series (see the module docstring for units)."""

    __tablename__ = "samples"
    __table_args__ = (Index(None, "trial_id", "t"),)

    trial_id: Mapped[int] = mapped_column(
        ForeignKey("trials.id", ondelete="CASCADE"), primary_key=True, autoincrement=False)
    seq: Mapped[int] = mapped_column(primary_key=True, autoincrement=False)
    t: Mapped[float] = mapped_column(Double)
    stick_x: Mapped[float] = mapped_column(Double)
    stick_y: Mapped[float] = mapped_column(Double)
    buttons: Mapped[int]
    q1: Mapped[float] = mapped_column(Double)
    q2: Mapped[float] = mapped_column(Double)
    q3: Mapped[float] = mapped_column(Double)
    q4: Mapped[float] = mapped_column(Double)
    q5: Mapped[float] = mapped_column(Double)
    q6: Mapped[float] = mapped_column(Double)
    q7: Mapped[float] = mapped_column(Double)
    qd_cmd1: Mapped[float] = mapped_column(Double)
    qd_cmd2: Mapped[float] = mapped_column(Double)
    qd_cmd3: Mapped[float] = mapped_column(Double)
    qd_cmd4: Mapped[float] = mapped_column(Double)
    qd_cmd5: Mapped[float] = mapped_column(Double)
    qd_cmd6: Mapped[float] = mapped_column(Double)
    qd_cmd7: Mapped[float] = mapped_column(Double)
    ee_x: Mapped[float] = mapped_column(Double)
    ee_y: Mapped[float] = mapped_column(Double)
    ee_z: Mapped[float] = mapped_column(Double)
    ee_qw: Mapped[float] = mapped_column(Double)
    ee_qx: Mapped[float] = mapped_column(Double)
    ee_qy: Mapped[float] = mapped_column(Double)
    ee_qz: Mapped[float] = mapped_column(Double)
    cup_x: Mapped[float | None] = mapped_column(Double)
    cup_y: Mapped[float | None] = mapped_column(Double)
    cup_z: Mapped[float | None] = mapped_column(Double)
    cup_qw: Mapped[float | None] = mapped_column(Double)
    cup_qx: Mapped[float | None] = mapped_column(Double)
    cup_qy: Mapped[float | None] = mapped_column(Double)
    cup_qz: Mapped[float | None] = mapped_column(Double)
    flags: Mapped[int] = mapped_column(default=0)


_TABLE_VALUES = tuple(c.name for c in TrialSample.__table__.columns)[2:]  # after trial_id, seq
if _TABLE_VALUES != SAMPLE_VALUE_COLUMNS:  # pragma: no cover - a mistake in this file or in app.sample
    raise RuntimeError(f"the samples table's columns {_TABLE_VALUES} are not app.sample's {SAMPLE_VALUE_COLUMNS}")
