"""trials: the server that runs each

Several servers may share one database; a server's start-up, and every server's
sweep, interrupt only trials whose server has stopped (``app.db.server_presence``).
Trials stored before have none (NULL: their server is taken to have stopped).

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-21
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0003'
down_revision: str | None = '0002'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table('trials') as batch:
        batch.add_column(sa.Column('server_id', sa.String(length=32), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table('trials') as batch:
        batch.drop_column('server_id')
