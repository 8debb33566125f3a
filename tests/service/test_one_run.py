"""``demdoe worker --one-run``: the worker of a Kubernetes Job per run (KEDA ScaledJob).

A real worker process on a queue of its own takes one run of a two-run study, completes it
and exits 0; the other run's message waits in Redis for the next Job, whose worker takes it.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import redis
from fastapi.testclient import TestClient

from api.app import create_app
from store.db import session_scope
from store.keys import create_key
from store.migrate import upgrade
from tests.service.conftest import Service, make_settings
from tests.service.helpers import ROOT, surrogate_document, wait_for

pytestmark = [pytest.mark.slow, pytest.mark.timeout(180)]


def _one_run_worker(svc: Service, name: str) -> subprocess.Popen[bytes]:
    log = (svc.log_dir / f"{name}.log").open("ab")
    return subprocess.Popen(
        [sys.executable, "-m", "worker.cli", "worker", "--queues", "simulation",
         "--one-run", "--name", f"{name}@one-run", "--loglevel", "INFO"],
        env=svc.env, stdout=log, stderr=subprocess.STDOUT, cwd=ROOT, start_new_session=True)


def test_a_one_run_worker_takes_one_run_and_exits(tmp_path: Path, session_tag: str) -> None:
    url = f"sqlite:///{tmp_path / 'one.db'}"
    settings = make_settings(url, tmp_path / "runs", f"demdoe-test-{session_tag}-onerun")
    upgrade(url)
    with session_scope(url) as s:
        keys = {"alice": create_key(s, f"alice-onerun-{session_tag}", "user")}
    svc = Service("onerun", settings, TestClient(create_app(settings, migrate=False)), keys,
                  tmp_path)
    doc: dict[str, Any] = surrogate_document(cost_s=0.5, models={
        "chopping_rate": {"Intercept": 96.0, "A": 1.5},
        "throwing_cv": {"Intercept": 10.0, "A": -0.2}})
    doc["factors"] = doc["factors"][:1]
    doc["design"] = {"type": "full_factorial", "levels": 2, "seed": 3}
    doc["model"] = {"order": "linear"}
    r = svc.client.post("/studies", json=doc, headers=svc.headers("alice"))
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    broker = redis.Redis.from_url(settings.redis_url)
    try:
        assert broker.llen(settings.simulation_queue) == 2
        for done in (1, 2):
            proc = _one_run_worker(svc, f"job{done}")
            try:
                assert proc.wait(timeout=90) == 0, (svc.log_dir / f"job{done}.log").read_text()
            finally:
                if proc.poll() is None:
                    proc.kill()
                    proc.wait()
            runs = svc.client.get(f"/studies/{sid}/runs", headers=svc.headers("alice")).json()
            states = sorted(x["state"] for x in runs)
            assert states.count("completed") == done, runs
            assert all(x["attempts"] <= 1 for x in runs), runs
            # the run not taken is still queued, its message waiting for the next Job
            wait_for(lambda done=done: broker.llen(settings.simulation_queue) == 2 - done,
                     10, "the queue length to follow")
    finally:
        broker.delete(settings.simulation_queue, settings.analysis_queue)
        broker.close()
        svc.client.close()
