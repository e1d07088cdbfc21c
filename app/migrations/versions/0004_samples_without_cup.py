"""samples: the cup's columns may be NULL

A trial on a real Franka has no simulated cup: its samples store NULL there. Samples
stored before all have a cup.

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-25
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0004'
down_revision: str | None = '0003'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

CUP_COLUMNS = ("cup_x", "cup_y", "cup_z", "cup_qw", "cup_qx", "cup_qy", "cup_qz")


def upgrade() -> None:
    with op.batch_alter_table('samples') as batch:
        for name in CUP_COLUMNS:
            batch.alter_column(name, existing_type=sa.Double(), nullable=True)


def downgrade() -> None:
    """Refused while a sample without a cup is stored (NOT NULL would fail on it)."""
    with op.batch_alter_table('samples') as batch:
        for name in CUP_COLUMNS:
            batch.alter_column(name, existing_type=sa.Double(), nullable=False)
