"""studies.document_json: the document as the API answers it, for the hot GETs to pass on

The hot GETs splice this text into their answers instead of decoding the stored document
and encoding it again (``store/answers.py``, docs/service.md, Load). New rows get it from
the table's document setter; this backfills the rows stored before.

Safe on a big table: the column is a plain nullable ADD COLUMN (no rewrite, no batch
rebuild, which would drop SQLite's AUTOINCREMENT of 0002) and is committed at once, so
PostgreSQL's exclusive lock of the ALTER is not held while the rows are written; then the
rows are read and written in batches of :data:`BATCH` by id (memory bounded), each batch
one UPDATE committed on its own, so a writer waits for one batch at most and an interrupted
backfill keeps what it wrote: a row left NULL is answered by the old path, and the next
start runs this again (the version is stamped only at the end), which finds the column
there and writes only the rows still NULL. A document that cannot be serialised stays NULL.

Revision ID: 0011
Revises: 0010
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

from store.answers import document_json

revision = "0011"
down_revision = "0010"
branch_labels = None
depends_on = None

BATCH = 500

_studies = sa.table(
    "studies", sa.column("id", sa.Integer), sa.column("document", sa.JSON),
    sa.column("document_json", sa.Text),
)


def upgrade() -> None:
    columns = {c["name"] for c in sa.inspect(op.get_bind()).get_columns("studies")}
    if "document_json" not in columns:  # else an interrupted run of this added it
        op.add_column("studies", sa.Column("document_json", sa.Text(), nullable=True))
    with op.get_context().autocommit_block():
        backfill(op.get_bind())


def backfill(conn: sa.Connection, batch: int = BATCH) -> int:
    """Write ``document_json`` of every row without it, ``batch`` rows per statement (each
    its own transaction in the autocommit block); the number of rows written."""
    c = _studies.c
    last, written = 0, 0
    while True:
        rows = conn.execute(
            sa.select(c.id, c.document)
            .where(c.id > last, c.document_json.is_(None))
            .order_by(c.id).limit(batch)
        ).all()
        if not rows:
            return written
        last = rows[-1].id
        texts = {r.id: t for r in rows if (t := document_json(r.document)) is not None}
        if texts:
            conn.execute(
                sa.update(_studies)
                .where(c.id.in_(list(texts)), c.document_json.is_(None))
                .values(document_json=sa.case(texts, value=c.id))
            )
            written += len(texts)


def downgrade() -> None:
    with op.batch_alter_table("studies") as batch_op:
        batch_op.drop_column("document_json")
