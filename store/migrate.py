"""Alembic, driven from code: the service upgrades its database at start.

The migration scripts live in ``store/migrations``; no ``alembic.ini`` is needed, so an
installed package migrates the same way as a checkout.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from alembic import command
from alembic.config import Config
from sqlalchemy import create_engine, make_url, text
from sqlalchemy.pool import NullPool

from store.db import normalise_url

MIGRATIONS = Path(__file__).parent / "migrations"
#: The PostgreSQL advisory lock (a 64-bit key, "demdoe-m") held around every upgrade. Why:
#: the API, workers, analysis worker and beat of a compose or Kubernetes deployment all
#: start at once against one empty database and each migrates it; without the lock two of
#: them run ``CREATE TABLE alembic_version`` together and the loser dies at start
#: (UniqueViolation on pg_type), found when docker-compose.yml first ran (docs/cluster.md).
MIGRATION_LOCK = int.from_bytes(b"demdoe-m", "big")


def alembic_config(url: str) -> Config:
    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS))
    # ConfigParser interpolation: a literal '%' in a password must be doubled.
    cfg.set_main_option("sqlalchemy.url", normalise_url(url).replace("%", "%%"))
    return cfg


@contextmanager
def migration_lock(url: str) -> Iterator[None]:
    """One migrating process at a time per PostgreSQL database; the others wait, then find
    the schema at head. SQLite serialises writers itself (and one file has one host)."""
    u = normalise_url(url)
    if make_url(u).get_backend_name() != "postgresql":
        yield
        return
    engine = create_engine(u, poolclass=NullPool)
    try:
        with engine.connect() as conn:
            # session-level: held across the migration's own transactions, and released
            # by the server if this process dies
            conn.execute(text("SELECT pg_advisory_lock(:k)"), {"k": MIGRATION_LOCK})
            conn.commit()
            try:
                yield
            finally:
                conn.execute(text("SELECT pg_advisory_unlock(:k)"), {"k": MIGRATION_LOCK})
                conn.commit()
    finally:
        engine.dispose()


def upgrade(url: str, revision: str = "head") -> None:
    with migration_lock(url):
        command.upgrade(alembic_config(url), revision)


def downgrade(url: str, revision: str) -> None:
    command.downgrade(alembic_config(url), revision)
