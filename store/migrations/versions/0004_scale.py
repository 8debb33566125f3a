"""runs: the external scheduler's state of a claimed run (Slurm)

Revision ID: 0004
Revises: 0003

- ``runs.scheduler_state``: the state the cluster's scheduler reports for the run's job
  (``PENDING``, ``RUNNING``, ``COMPLETED`` ...), null for a run the worker executes itself.
- ``runs.scheduler_reason``: why the scheduler holds the job (squeue's reason, e.g.
  ``Resources``, ``Priority``, ``JobHeldUser``).
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0004"
down_revision = "0003"
branch_labels = None
depends_on = None

COLUMNS: tuple[sa.Column[object], ...] = (
    sa.Column("scheduler_state", sa.String(length=32)),
    sa.Column("scheduler_reason", sa.String(length=200)),
)


def upgrade() -> None:
    with op.batch_alter_table("runs") as batch_op:
        for column in COLUMNS:
            batch_op.add_column(column)


def downgrade() -> None:
    with op.batch_alter_table("runs") as batch_op:
        for column in COLUMNS:
            batch_op.drop_column(str(column.name))
