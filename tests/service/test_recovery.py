"""Recovery: beat's sweeper re-sends work a crash left without a message, and a run is
retried by hand. Real Redis, real worker processes, SQLite and PostgreSQL.

A crash is reproduced by doing what the crashed process did up to the crash with the same
store functions it uses (commit the study; complete the last run) and not sending the
message that would have followed.
"""

from __future__ import annotations

import logging
import shutil
import uuid
from collections.abc import Iterator
from datetime import timedelta
from pathlib import Path
from typing import Any

import psycopg
import pytest
import redis
from sqlalchemy import func, select

from solver.backends import get_backend
from solver.errors import SimulationError
from solver.study import study_from_mapping
from store import runs as run_store
from store.db import session_scope
from store.dispatch import client, enqueue_analysis, enqueue_runs
from store.keys import authenticate, create_key
from store.migrate import upgrade
from store.rundirs import run_dir
from store.studies import create_study
from store.tables import Analysis, Event, Run, utcnow
from store.tables import Study as StudyRow
from tests.service.conftest import BACKENDS, PG_ADMIN, Service, make_settings, sqlite_service
from tests.service.helpers import surrogate_document, wait_for
from worker.sweeper import SLURM_WARNING_REPEAT, live_task_ids, sweep

pytestmark = pytest.mark.timeout(240)


@pytest.fixture(scope="module", params=BACKENDS)
def own(
    request: pytest.FixtureRequest,
    tmp_path_factory: pytest.TempPathFactory,
    session_tag: str,
    redis_client: redis.Redis,
) -> Iterator[Service]:
    """A service on a database of its own, with workers: a sweep looks at every study in
    the database, and the shared one holds other tests' studies whose messages were dropped
    on purpose (they would all be re-sent)."""
    tag = f"{session_tag}_{request.param}_recovery"
    base = tmp_path_factory.mktemp(f"recovery-{request.param}")
    if request.param == "sqlite":
        url = f"sqlite:///{base / 'demdoe.db'}"
    else:
        with psycopg.connect(PG_ADMIN, autocommit=True, connect_timeout=5) as conn:
            conn.execute(f'CREATE DATABASE "demdoe_test_{tag}"')
        url = f"postgresql+psycopg://postgres@127.0.0.1:5432/demdoe_test_{tag}"
    settings = make_settings(url, base / "runs", f"demdoe-test-{tag}", sweep_grace_s=60.0)
    upgrade(url)
    with session_scope(url) as s:
        keys = {"alice": create_key(s, f"alice-{tag}")}
    from fastapi.testclient import TestClient

    from api.app import create_app

    svc = Service(request.param, settings, TestClient(create_app(settings, migrate=False)), keys,
                  base)
    svc.ensure_workers()
    yield svc
    svc.stop_workers()
    svc.client.close()
    redis_client.delete(settings.simulation_queue, settings.analysis_queue)
    if request.param == "postgresql":
        from store.db import dispose_all

        dispose_all()
        with psycopg.connect(PG_ADMIN, autocommit=True) as conn:
            conn.execute(f'DROP DATABASE IF EXISTS "demdoe_test_{tag}" WITH (FORCE)')


def _stranded_study(svc: Service, **simulation: Any) -> int:
    """What a crash right after the API's commit leaves: the study and its queued runs, no
    message sent."""
    study = study_from_mapping(surrogate_document(**simulation))
    with session_scope(svc.settings.database_url) as s:
        who = authenticate(s, svc.keys["alice"])
        assert who is not None
        row = create_study(s, who.owner, study, max_runs=svc.settings.max_runs_per_study)
        sid = row.id
    return sid


def _count(svc: Service, sid: int, kind: str, state: str) -> dict[int | None, int]:
    with session_scope(svc.settings.database_url) as s:
        rows = s.execute(
            select(Event.run_no, func.count())
            .where(Event.study_id == sid, Event.kind == kind, Event.state == state)
            .group_by(Event.run_no)
        ).all()
    return {no: int(n) for no, n in rows}


def _analyses(svc: Service, sid: int) -> list[Analysis]:
    with session_scope(svc.settings.database_url) as s:
        return list(s.scalars(select(Analysis).where(Analysis.study_id == sid)))


def _state(svc: Service, sid: int) -> str:
    r = svc.client.get(f"/studies/{sid}", headers=svc.headers("alice"))
    state: str = r.json()["state"]
    return state


def _later(svc: Service) -> Any:
    """A time past the sweeper's grace for everything created until now."""
    return utcnow() + timedelta(seconds=svc.settings.sweep_grace_s + 1)


def test_sweeper_skips_work_in_its_grace_or_with_a_live_message(
    own: Service, redis_client: redis.Redis
) -> None:
    # Sent to queues no worker reads, so the messages stay where the sweeper looks.
    idle = own.settings.model_copy(update={"queue_prefix": f"{own.settings.queue_prefix}-idle"})
    sid = _stranded_study(own)
    app = client(idle)
    try:
        assert sweep(app, idle).runs == []  # just created: its messages may be on their way
        first = sweep(app, idle, now=_later(own))
        assert first.runs == [(sid, n) for n in range(1, 18)]
        live = live_task_ids(redis_client, [idle.simulation_queue], idle.queue_prefix)
        assert len(live) == 17
        assert sweep(app, idle, now=_later(own)).runs == []  # every run has its message
        redis_client.delete(idle.simulation_queue)  # the broker lost them
        assert len(sweep(app, idle, now=_later(own)).runs) == 17
    finally:
        redis_client.delete(idle.simulation_queue, idle.analysis_queue)
        with session_scope(own.settings.database_url) as s:
            assert run_store.cancel_study(s, sid)


def test_sweeper_runs_a_study_whose_messages_were_never_sent_once(own: Service) -> None:
    sid = _stranded_study(own, cost_s=0.05)
    app = client(own.settings)
    swept = sweep(app, own.settings, now=_later(own))
    assert swept.runs == [(sid, n) for n in range(1, 18)] and swept.analyses == []
    # A duplicate of every message, as a second sweeper or a lost race would send.
    with session_scope(own.settings.database_url) as s:
        pairs = [(r.id, r.run_no) for r in s.scalars(select(Run).where(Run.study_id == sid))]
        row = s.get(StudyRow, sid)
        assert row is not None
        document, nonce = row.document, row.task_nonce
    enqueue_runs(app, own.settings, sid, pairs, document, nonce=nonce)
    wait_for(lambda: _state(own, sid) == "done", 120, "the swept study to finish")
    assert _count(own, sid, "run", "completed") == {n: 1 for n in range(1, 18)}
    assert _count(own, sid, "study", "done") == {None: 1}
    (analysis,) = _analyses(own, sid)
    assert analysis.status == "ok" and analysis.runs_used == 17


def _complete_without_analysis(svc: Service, sid: int, tmp: Path) -> None:
    """Do the workers' part with the store functions they use, and crash where the last one
    would have sent the analysis."""
    study = study_from_mapping(surrogate_document(cost_s=0))
    backend = get_backend(study)
    with session_scope(svc.settings.database_url) as s:
        run_ids = [r.id for r in s.scalars(select(Run).where(Run.study_id == sid))]
    settled = []
    for run_id in run_ids:
        with session_scope(svc.settings.database_url) as s:
            claim = run_store.claim(s, run_id, token=uuid.uuid4().hex, worker="test")
            assert claim is not None
        result = backend.run(claim.factors, run_dir(tmp, sid, claim.run_no))
        with session_scope(svc.settings.database_url) as s:
            settled.append(run_store.complete(s, claim, result, 0.01))
    assert settled[-1] is run_store.Settled.analyse  # ...and the process died here
    assert set(settled[:-1]) == {run_store.Settled.open}


def test_sweeper_analyses_a_study_stuck_in_analysing_once(own: Service, tmp_path: Path) -> None:
    sid = _stranded_study(own, cost_s=0)
    _complete_without_analysis(own, sid, tmp_path)
    assert _state(own, sid) == "analysing"
    app = client(own.settings)
    assert sweep(app, own.settings).analyses == []  # within the grace
    assert sweep(app, own.settings, now=_later(own)).analyses == [sid]
    enqueue_analysis(app, own.settings, sid)  # a duplicate
    wait_for(lambda: _state(own, sid) == "done", 120, "the stuck analysis to run")
    wait_for(
        lambda: not live_task_ids(
            redis.Redis.from_url(own.settings.redis_url),
            [own.settings.analysis_queue],
            own.settings.queue_prefix,
        ),
        60,
        "the duplicate analysis message to be consumed",
    )
    assert _count(own, sid, "study", "done") == {None: 1}
    assert _count(own, sid, "analysis", "ok") == {None: 1}
    (analysis,) = _analyses(own, sid)
    assert analysis.status == "ok" and analysis.runs_used == 17
    assert sweep(app, own.settings, now=_later(own)).analyses == []  # nothing left to do
    shutil.rmtree(tmp_path, ignore_errors=True)


def _seed_losing_one_run_that_passes_on_retry(tmp: Path) -> tuple[int, int]:
    """A seed for which the surrogate loses exactly one of the 17 runs on its first attempt
    and the second attempt of that run succeeds; found by running the backend itself on the
    run-directory names the service uses (failures are drawn per attempt)."""
    for seed in range(200):
        study = study_from_mapping(surrogate_document(cost_s=0, fail_probability=0.15, seed=seed))
        backend = get_backend(study)
        point = {"rotor_speed": 2000, "forward_speed": 1, "clearance": 10}
        lost = []
        for no in range(1, 18):
            try:
                backend.run(point, run_dir(tmp, seed, no))
            except SimulationError:
                lost.append(no)
        if len(lost) != 1:
            continue
        try:
            backend.run(point, run_dir(tmp, seed, lost[0]))
        except SimulationError:
            continue
        return seed, lost[0]
    raise AssertionError("no seed loses exactly one run that passes on retry")


def test_retry_of_a_lost_run_completes_it_and_the_study_is_analysed_again(
    live: Service, tmp_path: Path
) -> None:
    seed, lost = _seed_losing_one_run_that_passes_on_retry(tmp_path)
    h = live.headers("alice")
    r = live.client.post(
        "/studies", json=surrogate_document(cost_s=0.02, fail_probability=0.15, seed=seed),
        headers=h,
    )
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    wait_for(lambda: _state(live, sid) == "done", 120, "the study to finish")
    before = live.client.get(f"/studies/{sid}/runs/{lost}", headers=h).json()
    assert before["state"] == "abandoned" and before["attempts"] == 1
    assert live.client.get(f"/studies/{sid}/analysis", headers=h).json()["runs_used"] == 16

    url = f"/studies/{sid}/runs/{lost}/retry"
    assert live.client.post(url, headers=live.headers("bob")).status_code == 404
    other = 1 if lost != 1 else 2
    done = live.client.post(f"/studies/{sid}/runs/{other}/retry", headers=h)
    assert done.status_code == 409 and done.json()["detail"]["field"] == "state"
    r = live.client.post(url, headers=h)
    assert r.status_code == 202, r.text
    assert r.json()["state"] in ("queued", "running", "completed")
    wait_for(
        lambda: _state(live, sid) == "done" and len(_analyses(live, sid)) == 2,
        120,
        "the retried run and the new analysis",
    )
    after = live.client.get(f"/studies/{sid}/runs/{lost}", headers=h).json()
    assert after["state"] == "completed" and after["attempts"] == 1 and after["result"]
    a = live.client.get(f"/studies/{sid}/analysis", headers=h).json()
    assert a["status"] == "ok" and a["runs_used"] == 17
    assert _count(live, sid, "run", "completed") == {n: 1 for n in range(1, 18)}
    assert _count(live, sid, "study", "done") == {None: 2}


def test_retry_refuses_runs_that_are_not_lost_and_cancelled_studies(svc: Service) -> None:
    sid = _stranded_study(svc)
    h = svc.headers("alice")
    with session_scope(svc.settings.database_url) as s:
        run1 = s.scalar(select(Run).where(Run.study_id == sid, Run.run_no == 1))
        assert run1 is not None
        claim = run_store.claim(s, run1.id, token="t", worker="test")
        assert claim is not None
    running = svc.client.post(f"/studies/{sid}/runs/1/retry", headers=h)
    assert running.status_code == 409 and "running" in running.json()["detail"]["message"]
    assert svc.client.post(f"/studies/{sid}/runs/2/retry", headers=h).status_code == 409
    assert svc.client.post(f"/studies/{sid}/runs/99/retry", headers=h).status_code == 404
    with session_scope(svc.settings.database_url) as s:
        assert run_store.fail(
            s, claim, reason="boom", log_tail="", final=True, duration_s=0.0,
            max_failure_rate=1.0, min_failures_to_stop=17,
        ) is run_store.Settled.open
        assert run_store.cancel_study(s, sid)
    # Cancelled on purpose: its abandoned run stays abandoned.
    r = svc.client.post(f"/studies/{sid}/runs/1/retry", headers=h)
    assert r.status_code == 409 and "cancelled" in r.json()["detail"]["message"]


def _slurm_lines(caplog: pytest.LogCaptureFixture) -> list[str]:
    return [r.getMessage() for r in caplog.records if "Slurm" in r.getMessage()]


def test_a_beat_without_the_slurm_commands_warns_once_not_every_round(
    tmp_path: Path, session_tag: str, monkeypatch: pytest.MonkeyPatch,
    caplog: pytest.LogCaptureFixture,
) -> None:
    """Beat's sweeper with no ``squeue`` on its PATH: with the Slurm backend off it does not
    look for jobs (no line); with it on, one warning for many rounds, another when the
    error changes, a line when Slurm answers again, and the warning repeated only after
    ``SLURM_WARNING_REPEAT`` of sweep time."""
    svc = sqlite_service(tmp_path, "noslurm", session_tag)
    app = client(svc.settings)
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    monkeypatch.setenv("PATH", str(bin_dir))  # no Slurm command on it
    monkeypatch.delenv("DEMDOE_SLURM_ENABLED", raising=False)
    caplog.set_level(logging.INFO, logger="demdoe.sweeper")
    try:
        for _ in range(3):
            assert sweep(app, svc.settings).jobs_cancelled == []
        assert _slurm_lines(caplog) == []  # no Slurm backend: nothing looked for

        monkeypatch.setenv("DEMDOE_SLURM_ENABLED", "1")
        start = utcnow()
        for k in range(10):  # ten rounds, one every beat_interval_s
            sweep(app, svc.settings, now=start + k * timedelta(seconds=15))
        missing = "squeue is not on PATH (install Slurm's client commands)"
        assert _slurm_lines(caplog) == [
            f"could not look for orphaned Slurm jobs: {missing} (logged again when this "
            "changes, or in 60 min)"]

        squeue = bin_dir / "squeue"  # Slurm's commands installed, its controller down
        squeue.write_text("#!/bin/sh\necho 'squeue: error: Unable to contact slurm "
                          "controller (connect failure)' >&2\nexit 1\n")
        squeue.chmod(0o755)
        caplog.clear()
        for k in range(5):
            sweep(app, svc.settings, now=start + k * timedelta(seconds=15))
        (changed,) = _slurm_lines(caplog)
        assert "Unable to contact slurm controller" in changed

        caplog.clear()
        later = start + SLURM_WARNING_REPEAT  # the same error, an hour of rounds on
        sweep(app, svc.settings, now=later - timedelta(seconds=1))
        assert _slurm_lines(caplog) == []
        sweep(app, svc.settings, now=later)
        assert len(_slurm_lines(caplog)) == 1  # the reminder

        squeue.write_text("#!/bin/sh\nexit 0\n")  # the controller is back: no job running
        caplog.clear()
        for k in range(3):
            assert sweep(app, svc.settings, now=later + k * timedelta(seconds=15)) \
                .jobs_cancelled == []
        assert _slurm_lines(caplog) == [
            "Slurm answers again: orphaned Slurm jobs are looked for"]
    finally:
        svc.close()
