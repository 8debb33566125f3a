"""reliability: ids never reused, run leases, task nonces, schedule errors

Revision ID: 0002
Revises: 0001

- SQLite: every table is rebuilt with AUTOINCREMENT, so the id of a deleted newest row is
  never handed out again (SQLite's plain rowid reuses it; a reused study id met task ids the
  workers had revoked at the delete). PostgreSQL's sequences never reuse ids already.
- ``runs.lease_expires_at``: a running run's lease, renewed by its holder's heartbeat.
- ``studies.task_nonce``: part of the study's run task ids (unique across databases too).
- ``schedules.last_error``: why the schedule's last window failed (None after a success).
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

import store.tables

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None

TABLES = ("api_keys", "schedules", "studies", "runs", "events", "analyses", "measurements")
COLUMNS: tuple[tuple[str, sa.Column[object]], ...] = (
    ("runs", sa.Column("lease_expires_at", store.tables.UTCDateTime(timezone=True))),
    ("studies", sa.Column("task_nonce", sa.String(length=16))),
    ("schedules", sa.Column("last_error", sa.Text())),
)


def upgrade() -> None:
    sqlite = op.get_bind().dialect.name == "sqlite"
    for table, column in COLUMNS:
        with op.batch_alter_table(table) as batch_op:
            batch_op.add_column(column)
    if not sqlite:
        return
    for table in TABLES:
        with op.batch_alter_table(
            table, recreate="always", table_kwargs={"sqlite_autoincrement": True}
        ):
            pass


def downgrade() -> None:
    for table, column in COLUMNS:
        with op.batch_alter_table(table) as batch_op:
            batch_op.drop_column(str(column.name))
