"""Services that start together migrate one at a time (store/migrate.py's advisory lock).

docker-compose.yml starts the API, workers, analysis worker and beat at once against one
empty PostgreSQL database, and each migrates it at start; before the lock, the first real
``docker compose up`` lost beat and the analysis worker to concurrent
``CREATE TABLE alembic_version`` (UniqueViolation).
"""

from __future__ import annotations

import os
import subprocess
import sys
import uuid
from collections.abc import Iterator

import psycopg
import pytest

from store.migrate import MIGRATION_LOCK
from tests.service.conftest import PG_ADMIN
from tests.service.helpers import ROOT, wait_for

UPGRADE = "import sys; from store.migrate import upgrade; upgrade(sys.argv[1])"


@pytest.fixture
def empty_pg() -> Iterator[str]:
    """A database of its own with no schema yet, as a fresh deployment's."""
    name = f"demdoe_lock_{uuid.uuid4().hex[:10]}"
    with psycopg.connect(PG_ADMIN, autocommit=True) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    yield f"postgresql://postgres@127.0.0.1:5432/{name}"
    with psycopg.connect(PG_ADMIN, autocommit=True) as conn:
        conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


def _upgrade(url: str) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-c", UPGRADE, url], cwd=ROOT, text=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT)},
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)


def _has_schema(url: str) -> bool:
    with psycopg.connect(url) as conn:
        return conn.execute("SELECT to_regclass('alembic_version')").fetchone() != (None,)


def test_an_upgrade_waits_for_the_one_holding_the_lock(empty_pg: str) -> None:
    with psycopg.connect(empty_pg, autocommit=True) as holder:
        holder.execute("SELECT pg_advisory_lock(%s)", (MIGRATION_LOCK,))
        proc = _upgrade(empty_pg)
        try:
            # the starter is waiting on that very lock, and has created nothing meanwhile
            wait_for(lambda: holder.execute(
                "SELECT count(*) FROM pg_locks WHERE locktype = 'advisory' AND NOT granted"
            ).fetchone() == (1,) or proc.poll() is not None, 60, "the upgrade to wait")
            assert proc.poll() is None, proc.communicate()[0]
            assert not _has_schema(empty_pg)
        finally:
            holder.execute("SELECT pg_advisory_unlock(%s)", (MIGRATION_LOCK,))
        out, _ = proc.communicate(timeout=120)
        assert proc.returncode == 0, out
    assert _has_schema(empty_pg)


def test_starters_migrating_one_empty_database_at_once_all_start(empty_pg: str) -> None:
    procs = [_upgrade(empty_pg) for _ in range(4)]
    outs = [p.communicate(timeout=180)[0] for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0, 0], "\n".join(outs)
    with psycopg.connect(empty_pg) as conn:
        assert len(conn.execute("SELECT version_num FROM alembic_version").fetchall()) == 1
