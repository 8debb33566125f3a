"""Idempotency-Key on the creating POSTs (studies and clones, schedules, measured data,
discrepancy investigations, API keys), on SQLite and PostgreSQL.

A client that lost an answer sends the same request again with the same key and gets the
first study back (same id, the first status, ``Idempotent-Replayed: true``) while nothing
new is stored; the key is per owner, bound to the request's body, checked at the door, and
forgotten after ``idempotency_ttl_s``.
"""

from __future__ import annotations

import asyncio
import uuid
from datetime import timedelta
from pathlib import Path
from typing import Any

import httpx
import redis
from fastapi.testclient import TestClient
from sqlalchemy import func, select, update

from api.app import create_app
from store import idempotency
from store.db import session_scope
from store.dispatch import client
from store.keys import create_key
from store.migrate import upgrade
from store.tables import (
    ApiKey,
    Discrepancy,
    IdempotencyKey,
    Measurement,
    Run,
    Schedule,
    Study,
    utcnow,
)
from tests.service.conftest import Service, make_settings
from tests.service.helpers import ROOT, surrogate_document
from tests.service.test_discrepancy_api import _document as _synthetic_document
from tests.service.test_discrepancy_api import _measured
from tests.service.test_outages import DEAD_REDIS
from worker.sweeper import sweep


def _doc() -> dict[str, Any]:
    doc = surrogate_document()
    doc["name"] = f"idem-{uuid.uuid4().hex[:12]}"  # counts the studies one test stored
    return doc


def _post(svc: Service, doc: dict[str, Any], key: str | bytes, who: str = "alice",
          path: str = "/studies") -> httpx.Response:
    return svc.client.post(path, json=doc, headers={**svc.headers(who), "Idempotency-Key": key})


def _studies_named(svc: Service, name: str) -> list[int]:
    with session_scope(svc.settings.database_url) as s:
        return list(s.scalars(select(Study.id).where(Study.name == name)).all())


def _runs_of(svc: Service, study_id: int) -> int:
    with session_scope(svc.settings.database_url) as s:
        return int(s.scalar(select(func.count()).where(Run.study_id == study_id)) or 0)


def test_a_retry_with_the_same_key_and_body_answers_the_first_study(svc: Service) -> None:
    doc, key = _doc(), str(uuid.uuid4())
    first = _post(svc, doc, key)
    assert first.status_code == 201, first.text
    assert "Idempotent-Replayed" not in first.headers
    # the same document serialised otherwise (key order) is the same request
    again = _post(svc, dict(reversed(list(doc.items()))), key)
    assert again.status_code == 201, again.text
    assert again.headers["Idempotent-Replayed"] == "true"
    assert again.json()["id"] == first.json()["id"]
    assert _studies_named(svc, doc["name"]) == [first.json()["id"]]
    assert _runs_of(svc, first.json()["id"]) == 17  # its runs stored once


def test_the_same_key_with_another_body_is_refused_naming_the_header(svc: Service) -> None:
    doc, key = _doc(), str(uuid.uuid4())
    assert _post(svc, doc, key).status_code == 201
    other = {**doc, "name": doc["name"] + "-b"}
    r = _post(svc, other, key)
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert detail["field"] == "Idempotency-Key"
    assert "different request" in detail["message"] and detail["hint"]
    assert _studies_named(svc, other["name"]) == []
    # the same body on another endpoint is another request too
    sid = _studies_named(svc, doc["name"])[0]
    r = _post(svc, {"changes": {}}, key, path=f"/studies/{sid}/clone")
    assert r.status_code == 422 and r.json()["detail"]["field"] == "Idempotency-Key"


def test_keys_are_per_owner(svc: Service) -> None:
    doc, key = _doc(), str(uuid.uuid4())
    a = _post(svc, doc, key, "alice")
    b = _post(svc, doc, key, "bob")
    assert a.status_code == b.status_code == 201, (a.text, b.text)
    assert a.json()["id"] != b.json()["id"] and "Idempotent-Replayed" not in b.headers
    assert b.json()["owner"] != a.json()["owner"]
    assert sorted(_studies_named(svc, doc["name"])) == sorted([a.json()["id"], b.json()["id"]])


def test_a_bad_key_is_422_with_field_and_hint(svc: Service) -> None:
    for key in ("", "k" * 256, "clé".encode("latin-1")):
        doc = _doc()
        r = _post(svc, doc, key)
        assert r.status_code == 422, (key, r.text)
        detail = r.json()["detail"]
        assert detail["field"] == "Idempotency-Key" and detail["message"] and detail["hint"]
        assert _studies_named(svc, doc["name"]) == []
    assert _post(svc, _doc(), "k" * 255).status_code == 201


def test_concurrent_duplicates_create_one_study(svc: Service) -> None:
    doc, key = _doc(), str(uuid.uuid4())
    # On one event loop (the app's write gate is bound to one), handlers in its thread pool:
    # six requests with one key in flight at once, each in its own database transaction.
    headers = {**svc.headers("alice"), "Idempotency-Key": key}

    async def six() -> list[httpx.Response]:
        transport = httpx.ASGITransport(app=svc.client.app)
        async with httpx.AsyncClient(transport=transport, base_url="http://t") as http:
            return list(await asyncio.gather(
                *(http.post("/studies", json=doc, headers=headers) for _ in range(6))))

    answers = asyncio.run(six())
    assert all(r.status_code == 201 for r in answers), [r.text for r in answers]
    ids = {r.json()["id"] for r in answers}
    assert len(ids) == 1
    assert _studies_named(svc, doc["name"]) == list(ids)
    assert sum("Idempotent-Replayed" not in r.headers for r in answers) == 1
    assert _runs_of(svc, ids.pop()) == 17


def test_clone_takes_a_key(svc: Service) -> None:
    sid = _post(svc, _doc(), str(uuid.uuid4())).json()["id"]
    key, body = str(uuid.uuid4()), {"changes": {"design": {"center_points": 3}},
                                    "name": f"clone-{uuid.uuid4().hex[:8]}"}
    first = _post(svc, body, key, path=f"/studies/{sid}/clone")
    again = _post(svc, body, key, path=f"/studies/{sid}/clone")
    assert first.status_code == again.status_code == 201, (first.text, again.text)
    assert again.json()["id"] == first.json()["id"] and again.headers["Idempotent-Replayed"]
    assert _studies_named(svc, body["name"]) == [first.json()["id"]]
    # the source deleted since: the retry still answers the clone it made
    assert svc.client.delete(f"/studies/{sid}", headers=svc.headers("alice")).status_code == 204
    late = _post(svc, body, key, path=f"/studies/{sid}/clone")
    assert late.status_code == 201 and late.json()["id"] == first.json()["id"], late.text
    assert _post(svc, body, str(uuid.uuid4()), path=f"/studies/{sid}/clone").status_code == 404


def test_an_expired_key_is_new_again_and_purged(svc: Service) -> None:
    doc, key = _doc(), str(uuid.uuid4())
    first = _post(svc, doc, key).json()["id"]
    with session_scope(svc.settings.database_url) as s:
        s.execute(update(IdempotencyKey).where(IdempotencyKey.key == key)
                  .values(expires_at=utcnow() - timedelta(seconds=1)))
    second = _post(svc, doc, key)
    assert second.status_code == 201 and "Idempotent-Replayed" not in second.headers
    assert second.json()["id"] != first
    assert sorted(_studies_named(svc, doc["name"])) == sorted([first, second.json()["id"]])
    with session_scope(svc.settings.database_url) as s:
        s.execute(update(IdempotencyKey).where(IdempotencyKey.key == key)
                  .values(expires_at=utcnow() - timedelta(seconds=1)))
    with session_scope(svc.settings.database_url) as s:
        assert idempotency.purge(s) >= 1
    with session_scope(svc.settings.database_url) as s:
        assert s.scalar(select(IdempotencyKey).where(IdempotencyKey.key == key)) is None


def test_a_key_whose_study_was_deleted_is_409(svc: Service) -> None:
    doc, key = _doc(), str(uuid.uuid4())
    sid = _post(svc, doc, key).json()["id"]
    assert svc.client.delete(f"/studies/{sid}", headers=svc.headers("alice")).status_code == 204
    r = _post(svc, doc, key)
    assert r.status_code == 409, r.text
    assert r.json()["detail"]["field"] == "Idempotency-Key"
    assert _studies_named(svc, doc["name"]) == []


def test_a_202_is_replayed_as_202_and_beat_purges_expired_keys(
    empty_database: str, tmp_path: Path, redis_client: redis.Redis
) -> None:
    """Redis down: the first answer is 202 (stored, sent later), and so is its replay; the
    sweeper that sends the runs once Redis is back also deletes the key once expired."""
    prefix = f"demdoe-test-idem-{uuid.uuid4().hex[:8]}"
    up = make_settings(empty_database, tmp_path / "runs", prefix, sweep_grace_s=30.0,
                       idempotency_ttl_s=10.0)
    upgrade(empty_database)
    with session_scope(empty_database) as s:
        headers = {"X-API-Key": create_key(s, "alice-idem"), "Idempotency-Key": "k-202"}
    api = TestClient(create_app(up.model_copy(update={"redis_url": DEAD_REDIS}), migrate=False))
    first = api.post("/studies", json=surrogate_document(), headers=headers)
    again = api.post("/studies", json=surrogate_document(), headers=headers)
    api.close()
    assert first.status_code == again.status_code == 202, (first.text, again.text)
    assert again.json()["id"] == first.json()["id"] and again.headers["Idempotent-Replayed"]
    try:
        assert sweep(client(up), up).runs == []  # within grace and ttl: the key stays
        with session_scope(empty_database) as s:
            assert s.scalar(select(func.count()).select_from(IdempotencyKey)) == 1
        swept = sweep(client(up), up, now=utcnow() + timedelta(seconds=31))
        assert len(swept.runs) == 17
        with session_scope(empty_database) as s:
            assert s.scalar(select(func.count()).select_from(IdempotencyKey)) == 0
            assert s.scalar(select(func.count()).select_from(Study)) == 1
    finally:
        redis_client.delete(up.simulation_queue, up.analysis_queue)


# The other creating POSTs take the key through the same code (api/idempotent.py).

def _keyed(svc: Service, key: str, who: str = "alice") -> dict[str, str]:
    return {**svc.headers(who), "Idempotency-Key": key}


def _count(svc: Service, table: Any, *where: Any) -> int:
    with session_scope(svc.settings.database_url) as s:
        return int(s.scalar(select(func.count()).select_from(table).where(*where)) or 0)


def test_a_schedule_is_created_once_per_key(svc: Service) -> None:
    name = f"idem-{uuid.uuid4().hex[:12]}"
    body = {"name": name, "cron": "0 1 * * *", "timezone": "UTC",
            "template": surrogate_document()}
    key = str(uuid.uuid4())
    first = svc.client.post("/schedules", json=body, headers=_keyed(svc, key))
    again = svc.client.post("/schedules", json=body, headers=_keyed(svc, key))
    assert first.status_code == again.status_code == 201, (first.text, again.text)
    assert again.headers["Idempotent-Replayed"] == "true"
    assert "Idempotent-Replayed" not in first.headers
    assert again.json()["id"] == first.json()["id"]
    assert _count(svc, Schedule, Schedule.name == name) == 1
    other = svc.client.post("/schedules", json={**body, "cron": "0 2 * * *"},
                            headers=_keyed(svc, key))
    assert other.status_code == 422 and other.json()["detail"]["field"] == "Idempotency-Key"
    sid = first.json()["id"]
    assert svc.client.delete(f"/schedules/{sid}", headers=svc.headers("alice")).status_code \
        == 204
    gone = svc.client.post("/schedules", json=body, headers=_keyed(svc, key))
    assert gone.status_code == 409 and "schedule" in gone.json()["detail"]["message"]
    assert _count(svc, Schedule, Schedule.name == name) == 0


def test_concurrent_duplicates_create_one_schedule(svc: Service) -> None:
    name = f"idem-{uuid.uuid4().hex[:12]}"
    body = {"name": name, "cron": "0 3 * * *", "timezone": "UTC",
            "template": surrogate_document()}
    headers = _keyed(svc, str(uuid.uuid4()))

    async def four() -> list[httpx.Response]:
        transport = httpx.ASGITransport(app=svc.client.app)
        async with httpx.AsyncClient(transport=transport, base_url="http://t") as http:
            return list(await asyncio.gather(
                *(http.post("/schedules", json=body, headers=headers) for _ in range(4))))

    answers = asyncio.run(four())
    assert all(r.status_code == 201 for r in answers), [r.text for r in answers]
    assert len({r.json()["id"] for r in answers}) == 1
    assert sum("Idempotent-Replayed" not in r.headers for r in answers) == 1
    assert _count(svc, Schedule, Schedule.name == name) == 1


def test_a_measured_data_upload_is_stored_once_per_key(svc: Service) -> None:
    sid = _post(svc, _doc(), str(uuid.uuid4())).json()["id"]
    data = (ROOT / "examples" / "reference_field_validation.csv").read_bytes()
    key, url = str(uuid.uuid4()), f"/studies/{sid}/measurements"
    first = svc.client.post(url, files={"file": ("field.csv", data, "text/csv")},
                            headers=_keyed(svc, key))
    # the same file in a new multipart body (another boundary) is the same request
    again = svc.client.post(url, files={"file": ("field.csv", data, "text/csv")},
                            headers=_keyed(svc, key))
    assert first.status_code == again.status_code == 201, (first.text, again.text)
    assert again.headers["Idempotent-Replayed"] == "true"
    assert again.json() == first.json()
    assert _count(svc, Measurement, Measurement.study_id == sid) == 1
    changed = data.replace(b"91.25", b"91.26")
    other = svc.client.post(url, files={"file": ("field.csv", changed, "text/csv")},
                            headers=_keyed(svc, key))
    assert other.status_code == 422 and other.json()["detail"]["field"] == "Idempotency-Key"
    assert _count(svc, Measurement, Measurement.study_id == sid) == 1


def test_a_discrepancy_investigation_is_queued_once_per_key(svc: Service) -> None:
    doc = _synthetic_document()
    sid = svc.client.post("/studies", json=doc, headers=svc.headers("alice")).json()["id"]
    body = {"measured": _measured(doc), "seeds": 2}
    key, url = str(uuid.uuid4()), f"/studies/{sid}/discrepancy"
    try:
        first = svc.client.post(url, json=body, headers=_keyed(svc, key))
        again = svc.client.post(url, json=body, headers=_keyed(svc, key))
        assert first.status_code == again.status_code == 202, (first.text, again.text)
        assert again.headers["Idempotent-Replayed"] == "true"
        assert again.json()["id"] == first.json()["id"]
        assert _count(svc, Discrepancy, Discrepancy.study_id == sid) == 1
    finally:
        svc.client.post(f"/studies/{sid}/cancel", headers=svc.headers("alice"))


def test_an_api_key_is_made_once_per_key_and_its_secret_never_answered_again(
    svc: Service,
) -> None:
    label = f"idem-{uuid.uuid4().hex[:8]}"
    key = str(uuid.uuid4())
    first = svc.client.post("/keys", json={"label": label}, headers=_keyed(svc, key))
    assert first.status_code == 201, first.text
    again = svc.client.post("/keys", json={"label": label}, headers=_keyed(svc, key))
    assert again.status_code == 409, again.text
    detail = again.json()["detail"]
    assert detail["field"] == "Idempotency-Key"
    assert first.json()["prefix"] in detail["message"] and "DELETE /keys/" in detail["hint"]
    assert first.json()["key"] not in again.text
    assert _count(svc, ApiKey, ApiKey.label == label) == 1
