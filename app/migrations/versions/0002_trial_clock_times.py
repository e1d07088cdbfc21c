"""trials: the clock's paused and waiting times

A trial's clock may wait for the participant's page before it starts and pause
while the page is away; ``duration_s`` is its active time, these two the rest.
Trials stored before have neither (NULL: not measured).

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-17
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0002'
down_revision: str | None = '0001'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table('trials') as batch:
        batch.add_column(sa.Column('paused_s', sa.Double(), nullable=True))
        batch.add_column(sa.Column('waited_s', sa.Double(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table('trials') as batch:
        batch.drop_column('waited_s')
        batch.drop_column('paused_s')
