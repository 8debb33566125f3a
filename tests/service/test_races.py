"""Races between deliveries of one run, on a service of its own (SQLite, real workers).

- The sweeper racing a normal delivery: its check (no message in the queue, none held) and
  its send are not atomic, so a run a worker is taking at that instant is sent a second
  time. Here every run is sent again the moment it is seen running, the worst case. A copy
  that arrives while its run executes finds the holder's lease live and does nothing: the
  first attempt completes, and it is the only attempt directory.
- A pool process killed mid-run: the worker's main process gives its claim up before
  Celery puts the message back, so the redelivery runs the point at once (this service
  has no beat, and the lease is 120 s: nothing else would recover it in time).
- A manual retry (``POST .../retry``) while Celery's own retry of the failed run is still
  pending (its countdown is 3 s here): two messages for one run.

After each: every run completed exactly once (one ``completed`` event), one analysis, and
the run's files are those of the attempt whose result was stored.
"""

from __future__ import annotations

import json
import os
import signal
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from sqlalchemy import func, select

from store.db import session_scope
from store.dispatch import client, enqueue_runs
from store.rundirs import attempts_on_disk, run_dir
from store.tables import Analysis, Run
from store.tables import Study as StudyRow
from tests.service.conftest import Service, sqlite_service
from tests.service.helpers import surrogate_document, two_run_document, wait_for
from tests.service.test_recovery import _seed_losing_one_run_that_passes_on_retry
from worker.procgroup import PROCESS
from worker.sweeper import broker_messages

pytestmark = pytest.mark.timeout(240)

RETRY_BACKOFF_S = 3.0  # Celery's retry of a failed run waits this long: the race's window


@pytest.fixture(scope="module")
def racing(tmp_path_factory: pytest.TempPathFactory, session_tag: str) -> Iterator[Service]:
    svc = sqlite_service(tmp_path_factory.mktemp("races"), "races", session_tag,
                         retry_backoff_s=RETRY_BACKOFF_S, max_retries=2)
    svc.start_worker("simulation", 3, "sim")  # a process left idle to take a duplicate
    svc.start_worker("analysis", 1, "ana")
    yield svc
    svc.close()


def _done_once(svc: Service, sid: int) -> None:
    """The study is done with each run completed once, one analysis, and each run's files
    (its latest attempt's) hold the result that was stored."""
    wait_for(lambda: svc.get(f"/studies/{sid}")["state"] in ("done", "stopped", "cancelled"),
             120, "the study to end")
    with session_scope(svc.settings.database_url) as s:
        study = s.get(StudyRow, sid)
        assert study is not None and study.state == "done", study and study.stop_reason
        runs = list(s.scalars(select(Run.run_no).where(Run.study_id == sid)))
        analyses = s.scalar(select(func.count()).select_from(Analysis)
                            .where(Analysis.study_id == sid))
    done = svc.completed_counts(sid)
    assert done == {n: 1 for n in runs}, done
    assert analyses == 1
    svc.assert_files_hold_the_results(sid)


@pytest.mark.parametrize("doc", [surrogate_document(cost_s=0.3), two_run_document(cost_s=2.0)],
                         ids=["17 short runs", "2 long runs, an idle process"])
def test_a_run_sent_again_while_it_is_delivered_is_completed_once(
    racing: Service, doc: dict[str, Any]
) -> None:
    """With 17 short runs the copies mostly arrive after their run completed; with two
    long runs and an idle process each copy arrives while its run executes."""
    svc = racing
    sid = svc.submit(doc)
    n_runs = len(svc.client.get(f"/studies/{sid}/runs", headers=svc.headers("alice")).json())
    app = client(svc.settings)
    with session_scope(svc.settings.database_url) as s:
        row = s.get(StudyRow, sid)
        assert row is not None
        document, nonce = row.document, row.task_nonce
    sent: set[int] = set()
    end = time.monotonic() + 60
    while len(sent) < n_runs and time.monotonic() < end:
        with session_scope(svc.settings.database_url) as s:
            taken = s.execute(select(Run.id, Run.run_no).where(
                Run.study_id == sid, Run.state != "queued")).all()
        again = [(i, n) for i, n in taken if n not in sent]
        if again:  # what a sweeper that missed the message in a worker's hands sends
            enqueue_runs(app, svc.settings, sid, again, document, nonce=nonce)
            sent |= {n for _, n in again}
        time.sleep(0.05)
    assert len(sent) == n_runs
    _done_once(svc, sid)
    # Every duplicate was delivered and acknowledged, and none added a result.
    wait_for(lambda: not _messages_of(svc, sid), 60, "the duplicates to be consumed")
    _done_once(svc, sid)
    # No copy took a claim from the live holder: each run's first attempt stored its
    # result, and no second attempt directory was made.
    with session_scope(svc.settings.database_url) as s:
        tries = dict(s.execute(select(Run.run_no, Run.tries).where(Run.study_id == sid)).all())
    assert tries == {n: 1 for n in tries}, tries
    for n in tries:
        on_disk = [k for k, _ in attempts_on_disk(run_dir(svc.settings.runs_root, sid, n))]
        assert on_disk == [1], (n, on_disk)


def test_a_pool_process_killed_mid_run_is_recovered_at_once(racing: Service) -> None:
    svc = racing
    sid = svc.submit(two_run_document(cost_s=3.0))
    info = wait_for(
        lambda: (p := run_dir(svc.settings.runs_root, sid, 1) / "attempt-1" / PROCESS)
        .is_file() and json.loads(p.read_text()), 60, "run 1 to start")
    os.kill(info["supervisor_pid"], signal.SIGKILL)
    _done_once(svc, sid)
    with session_scope(svc.settings.database_url) as s:
        run = s.scalar(select(Run).where(Run.study_id == sid, Run.run_no == 1))
        assert run is not None
        assert (run.state, run.attempts, run.tries) == ("completed", 2, 2)
    log = (svc.log_dir / "sim.log").read_text(errors="replace")
    assert f"run id {run.id}: its worker process died; claim given up (open)" in log


def _messages_of(svc: Service, sid: int) -> set[str]:
    """The study's run messages still on the broker, waiting or held by a worker."""
    import redis

    r = redis.Redis.from_url(svc.settings.redis_url)
    try:
        found = broker_messages(r, [svc.settings.simulation_queue], svc.settings.queue_prefix)
    finally:
        r.close()
    return {t for t in found.all_ids() if f"-study-{sid}-" in t}


def test_a_manual_retry_while_celerys_retry_is_pending_completes_the_run_once(
    racing: Service, tmp_path: Path
) -> None:
    svc = racing
    seed, lost = _seed_losing_one_run_that_passes_on_retry(tmp_path)
    h = svc.headers("alice")
    sid = svc.submit(surrogate_document(cost_s=0.05, fail_probability=0.15, seed=seed,
                                          fail_retryable=True))
    url = f"/studies/{sid}/runs/{lost}"
    failed = wait_for(lambda: (r := svc.client.get(url, headers=h).json())["state"] == "failed"
                      and r, 60, "the run's first attempt to fail", step=0.02)
    assert failed["attempts"] == 1  # Celery's retry is due in RETRY_BACKOFF_S
    r = svc.client.post(f"{url}/retry", headers=h)
    assert r.status_code == 202, r.text
    _done_once(svc, sid)
    time.sleep(RETRY_BACKOFF_S + 1)  # Celery's retry is delivered now: it must do nothing
    _done_once(svc, sid)
    attempts = [k for k, _ in attempts_on_disk(run_dir(svc.settings.runs_root, sid, lost))]
    assert attempts == [1, 2]  # the failed attempt and the manual retry's; no third
