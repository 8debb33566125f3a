"""A worker being drained (SIGTERM, as Kubernetes sends it) hands its run back.

deploy/k8s runs workers with ``REMAP_SIGTERM=SIGQUIT``: SIGTERM is Celery's cold shutdown,
which ends the running task at once (our process group and everything in it) and returns
the unacknowledged message to Redis, and the main process gives up the runs' claims
(``worker/lost.py``); another worker then runs the point again. Without it,
a warm shutdown waits for an hours-long run until the pod's grace period ends in SIGKILL.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator
from typing import Any

import pytest

from tests.service.conftest import Service, sqlite_service
from tests.service.helpers import two_run_document, wait_for

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]


@pytest.fixture
def drain_svc(tmp_path_factory: pytest.TempPathFactory, session_tag: str) -> Iterator[Service]:
    svc = sqlite_service(tmp_path_factory.mktemp("svc-drain"), "drain", session_tag)
    yield svc
    svc.close()


def _runs(svc: Service, sid: int) -> list[dict[str, Any]]:
    runs: list[dict[str, Any]] = svc.get(f"/studies/{sid}/runs")
    return runs


def test_sigterm_hands_the_running_point_back(drain_svc: Service) -> None:
    svc = drain_svc
    sid = svc.submit(two_run_document(cost_s=25.0))
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("REMAP_SIGTERM", "SIGQUIT")
        first = svc.start_worker("simulation", 2, "sim1")
        svc.start_worker("analysis", 1, "ana")
    wait_for(lambda: all(x["state"] == "running" for x in _runs(svc, sid)), 60,
             "both runs to be running")
    os.kill(first.pid, signal.SIGTERM)
    first.wait(timeout=30)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("REMAP_SIGTERM", "SIGQUIT")
        svc.start_worker("simulation", 2, "sim2")
    runs = wait_for(lambda: (rs := _runs(svc, sid)) and all(x["state"] == "completed"
                                                            for x in rs) and rs,
                    150, "the handed-back runs to complete on the other worker")
    # Run again, not finished by the drained worker (a warm shutdown would have let its
    # 25 s runs end at attempt 1), and at once: the test has no beat, so a run the drained
    # worker's claim still held would never be sent again.
    assert all(x["attempts"] == 2 for x in runs), runs
