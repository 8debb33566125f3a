"""discrepancy investigations' simulations are runs of the study

Revision ID: 0007
Revises: 0006

- ``runs.discrepancy_id``: the investigation a run belongs to (None: a run of the study's
  design). Indexed: the investigation counts its open runs on every run that settles.
- ``runs.variant``: what such a run simulates besides its factors: ``{"effects": {name:
  strength}, "seed": n}``.
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0007"
down_revision = "0006"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("runs") as batch_op:
        batch_op.add_column(sa.Column("discrepancy_id", sa.Integer(), nullable=True))
        batch_op.add_column(sa.Column("variant", sa.JSON(), nullable=True))
        batch_op.create_index("ix_runs_discrepancy_id", ["discrepancy_id"], unique=False)


def downgrade() -> None:
    with op.batch_alter_table("runs") as batch_op:
        batch_op.drop_index("ix_runs_discrepancy_id")
        batch_op.drop_column("variant")
        batch_op.drop_column("discrepancy_id")
