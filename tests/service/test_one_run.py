"""``demdoe worker --one-run``: the worker of a Kubernetes Job per run (KEDA ScaledJob).

A real worker process on a queue of its own takes one run of a two-run study, completes it
and exits 0; the other run's message waits in Redis for the next Job, whose worker takes it.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import redis

from tests.service.conftest import Service, sqlite_service
from tests.service.helpers import ROOT, two_run_document, wait_for

pytestmark = [pytest.mark.slow, pytest.mark.timeout(180)]


def _one_run_worker(svc: Service, name: str) -> subprocess.Popen[bytes]:
    log = (svc.log_dir / f"{name}.log").open("ab")
    return subprocess.Popen(
        [sys.executable, "-m", "worker.cli", "worker", "--queues", "simulation",
         "--one-run", "--name", f"{name}@one-run", "--loglevel", "INFO"],
        env=svc.env, stdout=log, stderr=subprocess.STDOUT, cwd=ROOT, start_new_session=True)


def test_a_one_run_worker_takes_one_run_and_exits(tmp_path: Path, session_tag: str) -> None:
    svc = sqlite_service(tmp_path, "onerun", session_tag)
    settings = svc.settings
    sid = svc.submit(two_run_document(cost_s=0.5))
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
