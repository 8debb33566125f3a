"""runs.tries: every claim of a run, counted for good (names its attempt directory)

``attempts`` goes back to zero on a manual retry (the run gets its automatic retries
again); ``tries`` never does, so ``run-<no>/attempt-<tries>`` is a new directory for every
claim, and a retried attempt never meets the files of an earlier one. Existing runs start
from their ``attempts``.

Revision ID: 0006
Revises: 0005
Create Date: 2026-12-24 11:20:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0006"
down_revision = "0005"
branch_labels = None
depends_on = None


def upgrade() -> None:
    # A plain ADD COLUMN (no batch rebuild, which would drop SQLite's AUTOINCREMENT of 0002).
    op.add_column("runs", sa.Column("tries", sa.Integer(), nullable=False, server_default="0"))
    op.execute("UPDATE runs SET tries = attempts")


def downgrade() -> None:
    with op.batch_alter_table("runs", schema=None) as batch_op:
        batch_op.drop_column("tries")
