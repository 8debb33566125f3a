"""Per-owner quotas answer 429 with Retry-After; files.zip is streamed and capped."""

from __future__ import annotations

import io
import socket
import threading
import time
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
import uvicorn
from fastapi.testclient import TestClient

from api.app import create_app
from api.writegate import WriteGate
from store.db import session_scope
from store.keys import create_key
from store.rundirs import run_dir
from tests.service.conftest import Service, make_settings
from tests.service.helpers import surrogate_document, wait_for


def _client(svc: Service, tmp_path: Path, **limits: Any) -> tuple[TestClient, dict[str, str]]:
    settings = make_settings(
        svc.settings.database_url, tmp_path / "runs", svc.settings.queue_prefix, **limits
    )
    with session_scope(svc.settings.database_url) as s:
        key = create_key(s, f"quota-{tmp_path.name}", "user")
    return TestClient(create_app(settings, migrate=False)), {"X-API-Key": key}


def _too_many(r: httpx.Response, field: str) -> None:
    assert r.status_code == 429, r.text
    assert int(r.headers["retry-after"]) > 0
    assert r.json()["detail"]["field"] == field


def test_running_studies_per_owner(svc: Service, tmp_path: Path) -> None:
    client, h = _client(svc, tmp_path, max_running_studies=2)
    doc = surrogate_document()
    for _ in range(2):
        assert client.post("/studies", json=doc, headers=h).status_code == 201
    _too_many(client.post("/studies", json=doc, headers=h), "studies")
    sid = client.get("/studies", headers=h).json()["items"][0]["id"]
    _too_many(client.post(f"/studies/{sid}/clone", json={}, headers=h), "studies")
    # another owner is not held back by this one's studies
    with session_scope(svc.settings.database_url) as session:
        other = {"X-API-Key": create_key(session, f"other-{tmp_path.name}", "user")}
    assert client.post("/studies", json=doc, headers=other).status_code == 201
    # a cancelled study frees its place
    assert client.post(f"/studies/{sid}/cancel", headers=h).status_code == 200
    assert client.post("/studies", json=doc, headers=h).status_code == 201
    client.close()


def test_queued_runs_per_owner(svc: Service, tmp_path: Path) -> None:
    client, h = _client(svc, tmp_path, max_queued_runs=20)
    doc = surrogate_document()  # 17 runs
    assert client.post("/studies", json=doc, headers=h).status_code == 201
    _too_many(client.post("/studies", json=doc, headers=h), "runs")
    assert client.get("/studies", headers=h).json()["total"] == 1
    client.close()


@pytest.fixture
def server(svc: Service, tmp_path: Path) -> Iterator[tuple[str, dict[str, str]]]:
    """The app with a stream limit of 2, under a real uvicorn in a thread."""
    settings = make_settings(
        svc.settings.database_url, tmp_path / "runs", svc.settings.queue_prefix,
        max_event_streams=2,
    )
    with session_scope(svc.settings.database_url) as s:
        key = create_key(s, f"streams-{svc.name}", "user")
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    config = uvicorn.Config(create_app(settings, migrate=False), host="127.0.0.1", port=port,
                            log_level="warning")
    srv = uvicorn.Server(config)
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    wait_for(lambda: srv.started, 20, "uvicorn")
    yield f"http://127.0.0.1:{port}", {"X-API-Key": key}
    srv.should_exit = True
    thread.join(timeout=20)


def test_open_event_streams_per_owner(server: tuple[str, dict[str, str]]) -> None:
    url, h = server
    with httpx.Client(base_url=url, timeout=10) as c:
        sid = c.post("/studies", json=surrogate_document(), headers=h).json()["id"]
        first = c.stream("GET", f"/studies/{sid}/events", headers=h)
        with httpx.Client(base_url=url, timeout=10) as c2, httpx.Client(base_url=url) as c3:
            r1 = first.__enter__()
            s2 = c2.stream("GET", f"/studies/{sid}/events", headers=h)
            r2 = s2.__enter__()
            assert r1.status_code == r2.status_code == 200
            _too_many(c3.get(f"/studies/{sid}/events", headers=h), "events")
            # an ended stream frees its slot
            s2.__exit__(None, None, None)
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline:
                r = c3.get(f"/studies/{sid}/events?follow=false", headers=h)
                if r.status_code == 200:
                    break
                time.sleep(0.2)
            assert r.status_code == 200, r.text
            first.__exit__(None, None, None)


def test_files_zip_is_streamed_and_capped(svc: Service, tmp_path: Path) -> None:
    client, h = _client(svc, tmp_path, max_zip_bytes=300_000)
    sid = client.post("/studies", json=surrogate_document(), headers=h).json()["id"]
    directory = run_dir(tmp_path / "runs", sid, 1)
    (directory / "post").mkdir(parents=True)
    (directory / "log.liggghts").write_text("step 1\n" * 10_000)
    (directory / "post" / "dump.bin").write_bytes(bytes(range(256)) * 400)
    r = client.get(f"/studies/{sid}/runs/1/files.zip", headers=h)
    assert r.status_code == 200 and r.headers["content-type"] == "application/zip"
    with zipfile.ZipFile(io.BytesIO(r.content)) as zf:
        names = sorted(zf.namelist())
        assert names == [f"study-{sid}-run-1/log.liggghts", f"study-{sid}-run-1/post/dump.bin"]
        assert zf.read(names[1]) == bytes(range(256)) * 400
        assert zf.testzip() is None
    (directory / "post" / "big.bin").write_bytes(b"\0" * 300_000)
    r = client.get(f"/studies/{sid}/runs/1/files.zip", headers=h)
    assert r.status_code == 413 and r.json()["detail"]["field"] == "files.zip"
    client.close()


def _write_gate(app: Any) -> WriteGate:
    """The app's write gate: the middleware chain is walked from the outermost layer."""
    node = app
    while node is not None and not isinstance(node, WriteGate):
        node = getattr(node, "middleware_stack", None) or getattr(node, "app", None)
    assert isinstance(node, WriteGate), "no write gate in the app"
    return node


def test_writes_past_the_slots_are_503_while_reads_go_on(
    services: Any, tmp_path: Path
) -> None:
    """SQLite locked by another writer: the writing request in the slot waits, the next one
    is 503 with Retry-After after DEMDOE_WRITE_WAIT_S, reads are answered meanwhile."""
    import sqlite3

    svc: Service = services("sqlite")
    settings = make_settings(
        svc.settings.database_url, tmp_path / "runs", svc.settings.queue_prefix,
        max_concurrent_writes=1, write_wait_s=0.5,
    )
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    srv = uvicorn.Server(uvicorn.Config(create_app(settings, migrate=False), host="127.0.0.1",
                                        port=port, log_level="warning"))
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    wait_for(lambda: srv.started, 20, "uvicorn")
    url, h = f"http://127.0.0.1:{port}", svc.headers("alice")
    lock = sqlite3.connect(svc.settings.database_url.removeprefix("sqlite:///"),
                           isolation_level=None)
    try:
        sid = httpx.post(f"{url}/studies", json=surrogate_document(), headers=h).json()["id"]
        lock.execute("BEGIN IMMEDIATE")  # another process writing for a long time
        results: dict[str, httpx.Response] = {}

        def create() -> None:
            results["first"] = httpx.post(
                f"{url}/studies", json=surrogate_document(), headers=h, timeout=60
            )

        first = threading.Thread(target=create)
        first.start()
        # the first create holds the only slot, waiting for the lock (a fixed sleep was too
        # short on a loaded machine: the second request then took the slot itself)
        gate = _write_gate(srv.config.loaded_app)
        wait_for(lambda: gate.full, 20, "the first create to take the write slot")
        t0 = time.monotonic()
        r = httpx.post(f"{url}/studies", json=surrogate_document(), headers=h, timeout=30)
        assert r.status_code == 503, r.text
        assert r.headers["retry-after"] and r.json()["detail"]["field"] == "database"
        assert time.monotonic() - t0 < 5
        t0 = time.monotonic()
        assert httpx.get(f"{url}/studies/{sid}", headers=h, timeout=30).status_code == 200
        assert time.monotonic() - t0 < 5
        lock.execute("ROLLBACK")
        first.join(timeout=60)
        assert results["first"].status_code == 201, results["first"].text
    finally:
        if lock.in_transaction:
            lock.execute("ROLLBACK")
        lock.close()
        srv.should_exit = True
        thread.join(timeout=20)
