"""discrepancies.wait_reason: why an investigation waits with none of its runs queued

Revision ID: 0009
Revises: 0008

An investigation whose next batch of runs would pass its owner's queue quota
(``DEMDOE_MAX_QUEUED_RUNS``) queues nothing and waits (beat's sweeper wakes it to try
again); this says so, with the counts, until the batch is queued.
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0009"
down_revision = "0008"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("discrepancies") as batch_op:
        batch_op.add_column(sa.Column("wait_reason", sa.Text(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("discrepancies") as batch_op:
        batch_op.drop_column("wait_reason")
