"""Outages of Redis and of the database, as the API sees them (SQLite and PostgreSQL).

A service that does not answer is a port nobody listens on (connection refused), or for
SQLite a database file that cannot be opened: what a stopped Redis or PostgreSQL looks like
to the API.
"""

from __future__ import annotations

import uuid
from collections.abc import Iterator
from datetime import timedelta
from pathlib import Path

import psycopg
import pytest
import redis
from fastapi.testclient import TestClient
from sqlalchemy import select

from api.app import create_app
from store.db import dispose_all, session_scope
from store.dispatch import client
from store.keys import create_key
from store.migrate import upgrade
from store.tables import Run, utcnow
from tests.service.conftest import BACKENDS, PG_ADMIN, make_settings
from tests.service.helpers import surrogate_document
from worker.sweeper import live_task_ids, sweep

DEAD_REDIS = "redis://127.0.0.1:1/0"


@pytest.fixture(params=BACKENDS)
def fresh_url(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[str]:
    """A database of its own: the sweep below looks at every queued run in it."""
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'demdoe.db'}"
        return
    name = f"demdoe_test_outage_{uuid.uuid4().hex[:8]}"
    with psycopg.connect(PG_ADMIN, autocommit=True, connect_timeout=5) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    yield f"postgresql+psycopg://postgres@127.0.0.1:5432/{name}"
    dispose_all()
    with psycopg.connect(PG_ADMIN, autocommit=True) as conn:
        conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


def test_a_study_posted_while_redis_is_down_is_stored_and_sent_by_the_sweeper(
    fresh_url: str, tmp_path: Path, redis_client: redis.Redis
) -> None:
    prefix = f"demdoe-test-outage-{uuid.uuid4().hex[:8]}"
    up = make_settings(fresh_url, tmp_path / "runs", prefix, sweep_grace_s=30.0)
    down = up.model_copy(update={"redis_url": DEAD_REDIS})
    upgrade(fresh_url)
    with session_scope(fresh_url) as s:
        key = create_key(s, "alice-outage")
    api = TestClient(create_app(down, migrate=False))
    r = api.post("/studies", json=surrogate_document(), headers={"X-API-Key": key})
    assert r.status_code == 202, r.text
    sid = r.json()["id"]
    assert r.json()["state"] == "running" and r.json()["progress"]["counts"]["queued"] == 17
    ready = api.get("/ready")
    assert ready.status_code == 503 and ready.json()["redis"]["ok"] is False
    assert "127.0.0.1" not in ready.text and ":1" not in ready.json()["redis"]["error"]
    api.close()
    try:
        # Redis is back: beat's sweeper sends every run of the study, once.
        swept = sweep(client(up), up, now=utcnow() + timedelta(seconds=31))
        assert swept.runs == [(sid, n) for n in range(1, 18)]
        live = live_task_ids(redis_client, [up.simulation_queue], prefix)
        with session_scope(fresh_url) as s:
            runs = s.scalars(select(Run).where(Run.study_id == sid)).all()
            assert all(r.state == "queued" for r in runs)
        assert len(live) == 17
    finally:
        redis_client.delete(up.simulation_queue, up.analysis_queue)


def test_a_database_that_does_not_answer_is_503_not_500(
    fresh_url: str, tmp_path: Path
) -> None:
    if fresh_url.startswith("sqlite"):
        dead = f"sqlite:///{tmp_path / 'no-such-dir' / 'demdoe.db'}"
    else:
        dead = "postgresql+psycopg://postgres@127.0.0.1:1/demdoe?connect_timeout=2"
    settings = make_settings(dead, tmp_path / "runs", "demdoe-test-dead-db")
    api = TestClient(create_app(settings, migrate=False), raise_server_exceptions=False)
    r = api.get("/studies", headers={"X-API-Key": "ddk_x_y"})
    assert r.status_code == 503, r.text
    assert r.json()["detail"]["message"] == "the database is not available"
    assert r.headers["retry-after"]
    r = api.post("/studies", json=surrogate_document(), headers={"X-API-Key": "ddk_x_y"})
    assert r.status_code == 503
    ready = api.get("/ready")
    assert ready.status_code == 503 and ready.json()["database"]["ok"] is False
    assert "127.0.0.1" not in ready.text and "no-such-dir" not in ready.text
    api.close()
