"""Outages of Redis and of the database, as the API sees them (SQLite and PostgreSQL).

A service that does not answer is a port nobody listens on (connection refused), or for
SQLite a database file that cannot be opened: what a stopped Redis or PostgreSQL looks like
to the API.
"""

from __future__ import annotations

import uuid
from datetime import timedelta
from pathlib import Path

import redis
from fastapi.testclient import TestClient
from sqlalchemy import select

from api.app import create_app
from store.db import session_scope
from store.dispatch import client
from store.keys import create_key
from store.migrate import upgrade
from store.tables import Run, utcnow
from tests.service.conftest import make_settings
from tests.service.helpers import surrogate_document
from worker.sweeper import live_task_ids, sweep

DEAD_REDIS = "redis://127.0.0.1:1/0"


def test_a_study_posted_while_redis_is_down_is_stored_and_sent_by_the_sweeper(
    empty_database: str, tmp_path: Path, redis_client: redis.Redis
) -> None:
    prefix = f"demdoe-test-outage-{uuid.uuid4().hex[:8]}"
    up = make_settings(empty_database, tmp_path / "runs", prefix, sweep_grace_s=30.0)
    down = up.model_copy(update={"redis_url": DEAD_REDIS})
    upgrade(empty_database)
    with session_scope(empty_database) as s:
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
        with session_scope(empty_database) as s:
            runs = s.scalars(select(Run).where(Run.study_id == sid)).all()
            assert all(r.state == "queued" for r in runs)
        assert len(live) == 17
    finally:
        redis_client.delete(up.simulation_queue, up.analysis_queue)


def test_a_database_that_does_not_answer_is_503_not_500(
    empty_database: str, tmp_path: Path
) -> None:
    if empty_database.startswith("sqlite"):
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


def test_a_failed_run_whose_retry_message_was_lost_is_sent_again(
    empty_database: str, tmp_path: Path, redis_client: redis.Redis
) -> None:
    from solver.study import study_from_mapping
    from store import runs as run_store
    from store.dispatch import run_task_id
    from store.studies import create_study

    prefix = f"demdoe-test-retry-{uuid.uuid4().hex[:8]}"
    settings = make_settings(empty_database, tmp_path / "runs", prefix, sweep_grace_s=30.0)
    upgrade(empty_database)
    with session_scope(empty_database) as s:
        row = create_study(s, "alice", study_from_mapping(surrogate_document()), max_runs=100)
        sid = row.id
        run_id = s.scalar(select(Run.id).where(Run.study_id == sid, Run.run_no == 1))
    assert run_id is not None
    with session_scope(empty_database) as s:
        claim = run_store.claim(s, run_id, token="t", worker="w")
        assert claim is not None
        run_store.fail(s, claim, reason="transient", log_tail="", final=False, duration_s=1.0,
                       max_failure_rate=1.0, min_failures_to_stop=100)
    # Its Celery retry was due in retry_backoff_s; Redis restarted and lost it.
    later = utcnow() + timedelta(seconds=30 + 60)
    try:
        swept = sweep(client(settings), settings, now=later)
        assert (sid, 1) in swept.runs
        assert run_task_id(prefix, sid, 1, None) in live_task_ids(
            redis_client, [settings.simulation_queue], prefix
        )
    finally:
        redis_client.delete(settings.simulation_queue, settings.analysis_queue)
