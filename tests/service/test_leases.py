"""Leases on running runs: no run stranded in ``running``, one live holder.

Real worker processes, a real beat process (its sweeper takes back runs whose lease
expired), real Redis, SQLite and PostgreSQL, with a 5 s lease so the suite stays short.
"""

from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from datetime import timedelta
from pathlib import Path
from typing import Any

import psycopg
import pytest
import redis
from fastapi.testclient import TestClient
from sqlalchemy import func, select, update
from sqlalchemy.exc import OperationalError

from api.app import create_app
from solver.study import study_from_mapping
from store import analyses
from store import runs as run_store
from store.db import session_scope
from store.dispatch import client, time_limits
from store.keys import create_key
from store.migrate import upgrade
from store.studies import create_study
from store.sweep import held_attempts
from store.tables import Analysis, Event, Run, utcnow
from store.tables import Study as StudyRow
from tests.service.conftest import BACKENDS, PG_ADMIN, Service, make_settings
from tests.service.helpers import ROOT, current_dir, surrogate_document, wait_for
from worker.holder import Holder
from worker.procgroup import PROCESS, Outcome, group_alive
from worker.sweeper import expire_leases
from worker.tasks import _record

pytestmark = pytest.mark.timeout(240)

LEASE_S = 5.0  # above the hard time limit of the hung-run test (1 + 2 x 1 s)
BEAT_S = 0.5
LAST_LEASE_S = 30.0  # a lease the beat cannot see expire while a test sweeps by itself

# The bounds of the waits below: what the code promises, from the settings set here, plus
# one margin for a loaded machine (the suite's workers, beat and database on 2 cores, at
# load 5-15). Each is the wait's timeout: "reached within the bound" is the only time
# asserted.
MARGIN_S = 15.0
# A silent holder's run is taken back: its lease runs out (renewed last before the holder
# went silent), then the next sweep round.
TAKEN_BACK_S = LEASE_S + BEAT_S + MARGIN_S


def _start_workers(svc: Service, which: list[tuple[str, str]]) -> None:
    """Start the workers side by side (one at a time doubles the suite's setup)."""
    procs = []
    for queue, name in which:
        log = (svc.log_dir / f"{name}.log").open("ab")
        procs.append((name, subprocess.Popen(
            [sys.executable, "-m", "worker.cli", "worker", "--queues", queue,
             "--concurrency", "1", "--name", f"{name}@{svc.name}", "--loglevel", "INFO"],
            env=svc.env, stdout=log, stderr=subprocess.STDOUT, cwd=ROOT,
            start_new_session=True,
        )))
    for name, proc in procs:
        svc.workers.append(proc)
        logfile = svc.log_dir / f"{name}.log"
        wait_for(lambda: "ready." in logfile.read_text(errors="replace")  # noqa: B023
                 or proc.poll() is not None, 90, f"worker {name} to start")  # noqa: B023
        assert proc.poll() is None, logfile.read_text(errors="replace")[-3000:]


@pytest.fixture(scope="module", params=BACKENDS)
def leased(
    request: pytest.FixtureRequest,
    tmp_path_factory: pytest.TempPathFactory,
    session_tag: str,
    redis_client: redis.Redis,
) -> Iterator[Service]:
    """A database of its own (the sweeper looks at every run in it), two simulation
    workers, an analysis worker and a beat process, all with a short lease."""
    tag = f"{session_tag}_{request.param}_leases"
    base = tmp_path_factory.mktemp(f"leases-{request.param}")
    if request.param == "sqlite":
        url = f"sqlite:///{base / 'demdoe.db'}"
    else:
        with psycopg.connect(PG_ADMIN, autocommit=True, connect_timeout=5) as conn:
            conn.execute(f'CREATE DATABASE "demdoe_test_{tag}"')
        url = f"postgresql+psycopg://postgres@127.0.0.1:5432/demdoe_test_{tag}"
    settings = make_settings(
        url, base / "runs", f"demdoe-test-{tag}", lease_s=LEASE_S, beat_interval_s=BEAT_S,
        sweep_grace_s=30.0, max_retries=2, soft_margin_s=1.0,
    )
    upgrade(url)
    with session_scope(url) as s:
        keys = {"alice": create_key(s, f"alice-{tag}")}
    svc = Service(request.param, settings, TestClient(create_app(settings, migrate=False)),
                  keys, base)
    _start_workers(svc, [("simulation", "simA"), ("simulation", "simB"), ("analysis", "ana")])
    beat_log = (base / "beat.log").open("ab")
    beat = subprocess.Popen(
        [sys.executable, "-m", "worker.cli", "beat"], env=svc.env, stdout=beat_log,
        stderr=subprocess.STDOUT, cwd=ROOT, start_new_session=True,
    )
    yield svc
    os.killpg(beat.pid, signal.SIGTERM)
    beat.wait(timeout=20)
    svc.stop_workers()
    svc.client.close()
    redis_client.delete(settings.simulation_queue, settings.analysis_queue)
    if request.param == "postgresql":
        from store.db import dispose_all

        dispose_all()
        with psycopg.connect(PG_ADMIN, autocommit=True) as conn:
            conn.execute(f'DROP DATABASE IF EXISTS "demdoe_test_{tag}" WITH (FORCE)')


def _submit(svc: Service, **sim: Any) -> int:
    r = svc.client.post("/studies", json=surrogate_document(**sim), headers=svc.headers("alice"))
    assert r.status_code == 201, r.text
    sid: int = r.json()["id"]
    return sid


def _runs(svc: Service, sid: int) -> list[Run]:
    with session_scope(svc.settings.database_url) as s:
        rows = list(s.scalars(select(Run).where(Run.study_id == sid).order_by(Run.run_no)))
        s.expunge_all()
    return rows


def _done(svc: Service, sid: int, timeout: float = 120) -> dict[str, Any]:
    h = svc.headers("alice")
    study: dict[str, Any] = wait_for(
        lambda: (b := svc.client.get(f"/studies/{sid}", headers=h).json())["state"]
        in ("done", "stopped", "cancelled") and b,
        timeout,
        f"study {sid} to finish",
    )
    return study


def _completed_once(svc: Service, sid: int) -> dict[int, int]:
    with session_scope(svc.settings.database_url) as s:
        rows = s.execute(
            select(Event.run_no, func.count())
            .where(Event.study_id == sid, Event.kind == "run", Event.state == "completed")
            .group_by(Event.run_no)
        ).all()
    return {int(n): int(c) for n, c in rows}


def test_a_superseded_holder_stops_and_its_late_return_writes_nothing(leased: Service) -> None:
    svc = leased
    sid = _submit(svc, cost_s=60.0)  # computed to its end, it would outlast the bound below
    first = wait_for(
        lambda: (p := current_dir(svc.settings.runs_root, sid, 1) / PROCESS).is_file()
        and (i := json.loads(p.read_text()))
        and group_alive(i["pgid"]) and i,
        60,
        "run 1 to be running",
    )
    (run1,) = [r for r in _runs(svc, sid) if r.run_no == 1]
    with session_scope(svc.settings.database_url) as s:  # a live holder's run is not taken
        assert run_store.claim(s, run1.id, token="duplicate", worker="test",
                               lease_s=LEASE_S) is None
    # The holder cut off from the database past its lease: in one transaction (no heartbeat
    # between) the lease runs out and a second delivery claims the run.
    with session_scope(svc.settings.database_url) as s:
        s.execute(update(Run).where(Run.id == run1.id)
                  .values(lease_expires_at=utcnow() - timedelta(seconds=1)))
        stolen = run_store.claim(s, run1.id, token="second-delivery", worker="test",
                                 lease_s=LEASE_S)
    assert stolen is not None and stolen.attempt == run1.attempts + 1
    # its holder reads the claim every poll and kills the run's group when it is lost
    wait_for(lambda: not group_alive(first["pgid"]), svc.settings.cancel_poll_s + MARGIN_S,
             "the superseded holder to stop")
    # The second "delivery" (this test) goes silent: its lease runs out, the sweeper queues
    # the run again and a worker completes it; the first holder wrote nothing meanwhile.
    (after,) = [r for r in _runs(svc, sid) if r.run_no == 1]
    assert after.claim_token == "second-delivery" and after.result is None
    wait_for(
        lambda: next(r for r in _runs(svc, sid) if r.run_no == 1).claim_token
        != "second-delivery",
        TAKEN_BACK_S,
        "the run to be taken back from the silent holder",
    )
    with session_scope(svc.settings.database_url) as s:  # the silent holder's late return
        assert run_store.complete(s, stolen, {"chopping_rate": 1.0}, 1.0) is (
            run_store.Settled.ignored
        )
    h = svc.headers("alice")
    assert svc.client.post(f"/studies/{sid}/cancel", headers=h).status_code == 200
    _done(svc, sid, 60)
    (final,) = [r for r in _runs(svc, sid) if r.run_no == 1]
    assert final.result is None or final.result.get("chopping_rate") != 1.0


def test_a_lease_that_expires_on_the_last_attempt_abandons_the_run(
    empty_database: str, tmp_path: Path, redis_client: redis.Redis
) -> None:
    """On a database of its own with the module's lease settings and no beat or worker: the
    module's beat (every BEAT_S) and workers, on `leased`'s database, swept the 0.01 s leases
    between this test's claims and re-sent the run, so a claim met a live lease (None; seen
    under two pytest processes at load 6-8)."""
    url = empty_database
    settings = make_settings(url, tmp_path / "runs", f"demdoe-test-lastlease-{os.getpid()}",
                             lease_s=LEASE_S, beat_interval_s=BEAT_S, sweep_grace_s=30.0,
                             max_retries=2, soft_margin_s=1.0)
    upgrade(url)
    study = study_from_mapping(surrogate_document())
    with session_scope(url) as s:
        row = create_study(s, "alice-leases", study, max_runs=100)
        sid = row.id
        run_id = s.scalar(select(Run.id).where(Run.study_id == sid, Run.run_no == 1))
    assert run_id is not None
    last = None
    for k in range(settings.max_retries + 1):  # every attempt's holder went silent
        if k:  # past the previous lease (a live one is never taken: the claim would be None)
            time.sleep(0.05)
        lease = LAST_LEASE_S if k == settings.max_retries else 0.01
        with session_scope(url) as s:
            last = run_store.claim(s, run_id, token=f"t{k}", worker="gone", lease_s=lease)
    assert last is not None and last.attempt == settings.max_retries + 1
    # which attempt's Slurm job the sweeper would leave alone (worker/slurm.py)
    keys = {(sid, 1, k) for k in range(1, last.tries + 1)}
    before = utcnow() - timedelta(seconds=60)  # every lease was live then
    with session_scope(url, readonly=True) as s:
        assert held_attempts(s, keys, before) == {(sid, 1, last.tries)}  # the last claim's
    try:
        swept = expire_leases(client(settings), settings,
                              utcnow() + timedelta(seconds=LAST_LEASE_S + 1))
    finally:
        redis_client.delete(settings.simulation_queue, settings.analysis_queue)
    assert swept.abandoned == [(sid, 1)] and swept.requeued == []
    with session_scope(url, readonly=True) as s:
        assert held_attempts(s, keys, before) == set()  # abandoned: its job is an orphan
        run = s.scalar(select(Run).where(Run.study_id == sid, Run.run_no == 1))
        assert run is not None
        assert run.state == "abandoned" and "lease expired" in (run.reason or "")


def test_a_run_killed_by_the_hard_time_limit_is_abandoned_with_the_reason(
    leased: Service,
) -> None:
    svc = leased
    _, _, hard = time_limits(svc.settings, surrogate_document(time_limit_s=1.0))
    sid = _submit(svc, cost_s=30.0, time_limit_s=1.0)
    info = wait_for(
        lambda: (p := current_dir(svc.settings.runs_root, sid, 1) / PROCESS).is_file()
        and json.loads(p.read_text()),
        60,
        "run 1 to start",
    )
    # The pool process hangs (stopped): it can neither stop the run at its own limit nor
    # honour Celery's soft limit, so Celery's hard limit kills it.
    os.kill(info["supervisor_pid"], signal.SIGSTOP)
    # Celery kills the pool process at the hard limit (counted from the task's start,
    # before the stop) and the worker's main process abandons the run at once
    run = wait_for(
        lambda: (r := next(x for x in _runs(svc, sid) if x.run_no == 1)).state != "running"
        and r,
        hard + MARGIN_S,
        "the hung run to be ended",
    )
    assert run.state == "abandoned", (run.state, run.reason)
    assert "hard time limit" in (run.reason or "")
    wait_for(lambda: not group_alive(info["pgid"]), 10, "the run's process group to die")
    assert svc.client.post(f"/studies/{sid}/cancel", headers=svc.headers("alice")).status_code \
        == 200


def test_a_killed_workers_run_is_queued_again_when_its_lease_expires(leased: Service) -> None:
    svc = leased
    sid = _submit(svc, cost_s=0.6)
    victim_worker = svc.workers[0]  # simA
    held = wait_for(
        lambda: next(
            (r for r in _runs(svc, sid) if r.state == "running" and (r.worker or "")
             .startswith("simA@")), None,
        ),
        60,
        "a run held by simA",
    )
    info = wait_for(
        lambda: (p := current_dir(svc.settings.runs_root, sid, held.run_no) / PROCESS)
        .is_file() and json.loads(p.read_text()), 30, "process.json")
    os.killpg(victim_worker.pid, signal.SIGKILL)  # the worker, its pool and its run: gone
    victim_worker.wait()
    svc.workers.remove(victim_worker)
    # Taken back once the lease ran out (the new message then queues behind the others).
    wait_for(
        lambda: next(r for r in _runs(svc, sid) if r.id == held.id).claim_token
        != held.claim_token,
        TAKEN_BACK_S,
        "the lost run to be taken back",
    )
    study = _done(svc, sid)
    assert study["state"] == "done" and study["progress"]["counts"]["completed"] == 17
    assert _completed_once(svc, sid) == {n: 1 for n in range(1, 18)}
    (run,) = [r for r in _runs(svc, sid) if r.id == held.id]
    assert run.state == "completed" and run.attempts == 2
    assert not group_alive(info["pgid"])


def test_the_poll_survives_a_database_that_does_not_answer(
    tmp_path: Any, caplog: pytest.LogCaptureFixture,
) -> None:
    # A PostgreSQL port nobody listens on: every connection fails (OperationalError).
    settings = make_settings(
        "postgresql+psycopg://postgres@127.0.0.1:1/none?connect_timeout=1", tmp_path, "x",
        lease_s=4.0, result_write_retries=2, result_write_backoff_s=0.01,
    )
    claim = run_store.Claim(1, 1, 1, "t", 1, {}, {})
    now = [0.0]
    holder = Holder(settings, claim, clock=lambda: now[0])
    assert holder() is False and holder.db_errors == 1  # the run goes on
    assert holder() is False and holder.db_errors == 1  # backing off: no second try yet
    now[0] += 0.2
    assert holder() is False and holder.db_errors == 2
    assert not holder.lost
    caplog.set_level(logging.WARNING, logger="demdoe.worker")
    with pytest.raises(OperationalError):  # the result write: retried, then given up
        _record(settings, claim, Outcome("ok", 1.0, result={"chopping_rate": 1.0}))
    retried = [r for r in caplog.records if "storing its outcome failed" in r.getMessage()]
    assert len(retried) == settings.result_write_retries  # three tries in all, then the lease


def test_a_claim_that_meets_a_database_outage_is_retried_a_bounded_number_of_times(
    tmp_path: Any,
) -> None:
    """The simulation task's claim retried on ``OperationalError`` (Celery's autoretry) gives
    up after ``CLAIM_RETRIES``: a database that stays down does not keep a delivery retrying
    for ever (it used to have ``max_retries=None``); the run stays ``queued`` for the
    sweeper. Celery's eager mode runs each retry at once, ignoring the backoff.

    Another worker app made first in the process, on a database that answers, must not lend
    this one its task: Celery's shared tasks did, and the claim then found no run 1 there
    and answered "skipped" (seen in CI after test_creation's worker apps)."""
    from celery.signals import task_retry

    from store.dispatch import SIMULATE_TASK
    from worker.app import make_app
    from worker.tasks import CLAIM_RETRIES

    other_url = f"sqlite:///{tmp_path / 'other.db'}"
    upgrade(other_url)
    make_app(make_settings(other_url, tmp_path / "other", "y")).finalize()
    settings = make_settings("postgresql+psycopg://postgres@127.0.0.1:1/none?connect_timeout=1",
                             tmp_path, "x")
    app = make_app(settings)
    app.conf.task_always_eager = True
    retries: list[object] = []

    def count(**_: Any) -> None:
        retries.append(_)

    task_retry.connect(count, weak=False)
    try:
        res = app.tasks[SIMULATE_TASK].apply(args=(1,))
    finally:
        task_retry.disconnect(count)
    assert res.state == "FAILURE" and isinstance(res.result, OperationalError), res.result
    assert len(retries) == CLAIM_RETRIES == 10


def _analysis_claim(svc: Service, sid: int) -> tuple[str, str | None, int]:
    with session_scope(svc.settings.database_url) as s:
        row = s.get(StudyRow, sid)
        assert row is not None
        return row.state, row.analysis_token, row.analysis_attempts


def _analysis_worker(svc: Service) -> subprocess.Popen[bytes]:
    return next(p for p in svc.workers if any(str(a).startswith("ana@") for a in p.args))


def _pool_child(main_pid: int) -> int:
    """The prefork pool's one process (concurrency 1) under the worker's main process."""
    children = wait_for(
        lambda: Path(f"/proc/{main_pid}/task/{main_pid}/children").read_text().split(),
        30, "the worker's pool process")
    return int(children[0])


def _stopped_mid_analysis(svc: Service, sid: int, pid: int) -> str:
    """Wait until the study's analysis is claimed, stop ``pid`` (SIGSTOP: a holder that
    can neither finish nor renew), and check the analysis was indeed still going."""
    token: str = wait_for(lambda: (c := _analysis_claim(svc, sid))[1] is not None and c[1],
                          120, f"study {sid}'s analysis to be claimed", step=0.01)
    os.kill(pid, signal.SIGSTOP)
    state, held, _ = _analysis_claim(svc, sid)
    assert (state, held) == ("analysing", token), "the analysis ended before the kill"
    return token


def _claimed_again(svc: Service, sid: int, token: str, within: float = 120) -> float:
    """When another delivery claimed the study's analysis (or it finished), ``within``
    seconds from now."""
    wait_for(lambda: (c := _analysis_claim(svc, sid))[1] not in (None, token)
             or c[0] != "analysing", within, "the analysis to be claimed again", step=0.05)
    return time.monotonic()


def _analysed_once(svc: Service, sid: int) -> None:
    study = _done(svc, sid, 120)
    assert study["state"] == "done"
    with session_scope(svc.settings.database_url) as s:
        rows = list(s.scalars(select(Analysis).where(Analysis.study_id == sid)))
    assert [r.status for r in rows] == ["ok"], [(r.status, r.error) for r in rows]


# Each analysis kill runs on one database (an analysis takes 10-25 s on a loaded machine);
# the store's side of the analysis claim is tested on both (the last test here).
@pytest.mark.parametrize("leased", ["sqlite"], indirect=True)
def test_a_killed_analysis_pool_process_is_given_up_at_once(leased: Service) -> None:
    """kill -9 of the pool process analysing: the worker's main process frees its claim
    before Celery puts the message back, so the redelivery analyses without waiting for
    the lease (a live lease would make it do nothing)."""
    svc = leased
    ana = _analysis_worker(svc)
    child = _pool_child(ana.pid)
    sid = _submit(svc, cost_s=0.05)
    token = _stopped_mid_analysis(svc, sid, child)
    os.kill(child, signal.SIGKILL)
    killed_at = time.monotonic()
    claimed_s = _claimed_again(svc, sid, token) - killed_at
    _analysed_once(svc, sid)
    print(f"\nanalysis pool process killed ({svc.name}): claimed again {claimed_s:.1f} s, "
          f"done {time.monotonic() - killed_at:.1f} s after the kill")
    log = (svc.log_dir / "ana.log").read_text(errors="replace")
    assert f"study {sid}: the process analysing it died; claim given up (requeued)" in log
    assert f"study {sid}: its analysis's lease expired" not in (
        svc.log_dir / "beat.log").read_text(errors="replace")


@pytest.mark.parametrize("leased", ["postgresql"], indirect=True)
def test_a_killed_analysis_worker_is_analysed_again_when_its_lease_expires(
    leased: Service,
) -> None:
    """kill -9 of the whole analysis worker mid-analysis: nobody puts the message back;
    the lease runs out, the sweeper drops the dead worker's message and sends the
    analysis again, and a fresh worker analyses the study once. The old holder's late
    result is refused."""
    svc = leased
    ana = _analysis_worker(svc)
    sid = _submit(svc, cost_s=0.05)
    token = _stopped_mid_analysis(svc, sid, _pool_child(ana.pid))
    os.killpg(ana.pid, signal.SIGKILL)
    ana.wait()
    killed_at = time.monotonic()
    svc.workers.remove(ana)
    _start_workers(svc, [("analysis", "ana")])
    # The sweeper sends the analysis again within TAKEN_BACK_S of the kill (long before
    # Redis's visibility timeout would), and the new worker takes it: by then, or, if it
    # was not ready by then, within a margin of being ready.
    assert svc.settings.broker_visibility_timeout_s > TAKEN_BACK_S
    within = max(killed_at + TAKEN_BACK_S - time.monotonic(), MARGIN_S)
    claimed_s = _claimed_again(svc, sid, token, within=within) - killed_at
    _analysed_once(svc, sid)
    print(f"\nanalysis worker killed ({svc.name}): claimed again {claimed_s:.1f} s, "
          f"done {time.monotonic() - killed_at:.1f} s after the kill (a new worker started "
          "meanwhile)")
    assert f"study {sid}: its analysis's lease expired; sent again" in (
        svc.log_dir / "beat.log").read_text(errors="replace")
    with session_scope(svc.settings.database_url) as s:  # the killed holder's late return
        assert not analyses.finish(s, sid, ok=True, token=token)


def test_an_analysis_claim_defers_duplicates_and_fails_the_study_when_attempts_are_spent(
    svc: Service,
) -> None:
    """The store's side, no worker: a live claim refuses a second one; an expired claim
    is taken back for another delivery while attempts remain, and then the study ends
    ``done`` with an analysis error saying why; a late holder stores nothing."""
    url = svc.settings.database_url
    with session_scope(url) as s:
        sid = create_study(s, "alice-analysis-lease", study_from_mapping(surrogate_document()),
                           max_runs=100).id
        s.execute(update(StudyRow).where(StudyRow.id == sid).values(state="analysing"))
    retries = svc.settings.max_retries
    for k in range(retries + 1):  # every claim's holder goes silent
        with session_scope(url) as s:
            held = analyses.claim(s, sid, token=f"t{k}", lease_s=60.0)
        assert held is not None and held.attempt == k + 1
        with session_scope(url) as s:  # a duplicate while the lease is live
            assert analyses.claim(s, sid, token="dup", lease_s=60.0) is None
        with session_scope(url) as s:  # not expired yet: nothing to take back
            assert analyses.expire(s, sid, held.token, max_retries=retries) is None
        later = utcnow() + timedelta(seconds=61)
        with session_scope(url) as s:
            outcome = analyses.expire(s, sid, held.token, max_retries=retries, now=later)
        assert outcome == ("failed" if k == retries else "requeued")
    with session_scope(url) as s:
        study = s.get(StudyRow, sid)
        assert study is not None and study.state == "done"
        (row,) = s.scalars(select(Analysis).where(Analysis.study_id == sid))
        assert row.status == "error" and row.error is not None
        assert row.error["type"] == "AnalysisLost" and "lease" in row.error["message"]
        assert f"/studies/{sid}/analysis" in row.error["hint"]
        assert not analyses.finish(s, sid, ok=True, token=f"t{retries}")  # the late holder
