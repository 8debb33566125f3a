"""studies.analysis_token, analysis_lease_expires_at, analysis_attempts: an analysis claim;
idempotency_keys.resource, resource_id: a key of any creating POST

An analysis is claimed like a run (``store/analyses.py``): the delivery that analyses the
study writes its token and a lease, renews the lease while it computes, and only the
holder of the token may store the result. A lease left to run out lets beat's sweeper
send the analysis again, or, with its attempts spent, end the study with the reason.

An Idempotency-Key now covers every creating POST, so its row names what it created
(``resource``, ``resource_id``); a study's key of 0008 keeps its study as its resource.
Plain ADD COLUMNs (no batch rebuild, which would drop SQLite's AUTOINCREMENT of 0002).

Revision ID: 0010
Revises: 0009
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

import store.tables

revision = "0010"
down_revision = "0009"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.add_column("studies", sa.Column("analysis_token", sa.String(length=64), nullable=True))
    op.add_column("studies", sa.Column("analysis_lease_expires_at",
                                       store.tables.UTCDateTime(timezone=True), nullable=True))
    op.add_column("studies", sa.Column("analysis_attempts", sa.Integer(), nullable=False,
                                       server_default="0"))
    op.add_column("idempotency_keys", sa.Column("resource", sa.String(length=32),
                                                nullable=False, server_default="study"))
    op.add_column("idempotency_keys", sa.Column("resource_id", sa.Integer(), nullable=True))
    op.execute("UPDATE idempotency_keys SET resource_id = study_id")


def downgrade() -> None:
    with op.batch_alter_table("idempotency_keys") as batch_op:
        batch_op.drop_column("resource_id")
        batch_op.drop_column("resource")
    with op.batch_alter_table("studies") as batch_op:
        batch_op.drop_column("analysis_attempts")
        batch_op.drop_column("analysis_lease_expires_at")
        batch_op.drop_column("analysis_token")
