"""A worker being drained (SIGTERM, as Kubernetes sends it) hands its run back.

deploy/k8s runs workers with ``REMAP_SIGTERM=SIGQUIT``: SIGTERM is Celery's cold shutdown,
which ends the running task at once (our process group and everything in it) and returns
the unacknowledged message to Redis; another worker then runs the point again. Without it,
a warm shutdown waits for an hours-long run until the pod's grace period ends in SIGKILL.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient

from api.app import create_app
from store.db import session_scope
from store.keys import create_key
from store.migrate import upgrade
from tests.service.conftest import Service, make_settings
from tests.service.helpers import surrogate_document, wait_for

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]


@pytest.fixture
def drain_svc(tmp_path_factory: pytest.TempPathFactory, session_tag: str) -> Iterator[Service]:
    base = tmp_path_factory.mktemp("svc-drain")
    url = f"sqlite:///{base / 'drain.db'}"
    settings = make_settings(url, base / "runs", f"demdoe-test-{session_tag}-drain")
    upgrade(url)
    with session_scope(url) as s:
        keys = {"alice": create_key(s, f"alice-drain-{session_tag}", "user")}
    svc = Service("drain", settings, TestClient(create_app(settings, migrate=False)), keys, base)
    yield svc
    svc.stop_workers()
    svc.client.close()


def _runs(svc: Service, sid: int) -> list[dict[str, Any]]:
    r = svc.client.get(f"/studies/{sid}/runs", headers=svc.headers("alice"))
    assert r.status_code == 200, r.text
    runs: list[dict[str, Any]] = r.json()
    return runs


def test_sigterm_hands_the_running_point_back(drain_svc: Service) -> None:
    svc = drain_svc
    doc = surrogate_document(cost_s=25.0, models={
        "chopping_rate": {"Intercept": 96.0, "A": 1.5},
        "throwing_cv": {"Intercept": 10.0, "A": -0.2}})
    doc["factors"] = doc["factors"][:1]
    doc["design"] = {"type": "full_factorial", "levels": 2, "seed": 3}
    doc["model"] = {"order": "linear"}
    r = svc.client.post("/studies", json=doc, headers=svc.headers("alice"))
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("REMAP_SIGTERM", "SIGQUIT")
        first = svc.start_worker("simulation", 2, "sim1")
        svc.start_worker("analysis", 1, "ana")
    wait_for(lambda: all(x["state"] == "running" for x in _runs(svc, sid)), 60,
             "both runs to be running")
    t0 = time.monotonic()
    os.kill(first.pid, signal.SIGTERM)
    first.wait(timeout=30)
    assert time.monotonic() - t0 < 20, "a drained worker must not wait for its runs"
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("REMAP_SIGTERM", "SIGQUIT")
        svc.start_worker("simulation", 2, "sim2")
    runs = wait_for(lambda: (rs := _runs(svc, sid)) and all(x["state"] == "completed"
                                                            for x in rs) and rs,
                    150, "the handed-back runs to complete on the other worker")
    assert all(x["attempts"] == 2 for x in runs), runs
