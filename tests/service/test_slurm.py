"""The slurm execution backend against a real one-node Slurm on this machine.

scripts/slurm_local.sh installs Debian's slurm-wlm and munge and starts munged, slurmctld and
slurmd (partition ``demdoe``, this machine's CPUs). A Celery worker of our own (its own
queue prefix and SQLite store) runs with ``DEMDOE_SLURM_ENABLED=1``: every run becomes an
sbatch job. Surrogate studies keep it short: one runs to its analysis; in one with slow runs
a job's process is killed (Slurm: FAILED, so the run is retried as a new job) and then the
study is cancelled (scancel: no job left). A job that Slurm keeps pending (the node's CPUs
taken by another job, then held) shows its run queued with Slurm's state and reason, for
longer than the run's lease and its Celery limits, and runs once released. Jobs whose
watchers died with their worker are cancelled: by the next claim of their run, or, when
none comes (the study cancelled or deleted, the runs abandoned), by beat's sweeper.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from sqlalchemy import select

from store import events
from store.db import session_scope
from store.dispatch import client as sender
from store.rundirs import run_dir as run_dir_of
from store.settings import Settings
from store.tables import Run, utcnow
from tests.service.conftest import Service, sqlite_service
from tests.service.helpers import (
    ROOT,
    current_dir,
    surrogate_document,
    two_run_document,
    wait_for,
)
from worker import slurm, sweeper

pytestmark = [pytest.mark.slow, pytest.mark.timeout(420)]


@pytest.fixture(scope="module")
def slurm_conf() -> Iterator[str]:
    res = subprocess.run(["bash", str(ROOT / "scripts" / "slurm_local.sh"), "start"],
                         capture_output=True, text=True, timeout=360)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-3000:]
    conf = res.stdout.strip().splitlines()[-1]
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SLURM_CONF", conf)
        yield conf


@pytest.fixture(scope="module")
def slurm_svc(slurm_conf: str, tmp_path_factory: pytest.TempPathFactory,
              session_tag: str) -> Iterator[Service]:
    # a short lease: a run pending in Slurm's queue outlives several of them
    svc = sqlite_service(tmp_path_factory.mktemp("svc-slurm"), "slurm", session_tag,
                         max_retries=2, lease_s=4.0)
    _slurm_worker(svc, "simulation", "sim")
    svc.start_worker("analysis", 1, "ana")
    yield svc
    svc.close()


def _slurm_worker(svc: Service, queues: str, name: str) -> None:
    """A worker of two processes whose runs are sbatch jobs on partition ``demdoe``."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("DEMDOE_SLURM_ENABLED", "1")
        mp.setenv("DEMDOE_SLURM_PARTITION", "demdoe")
        mp.setenv("DEMDOE_SLURM_POLL_S", "0.3")
        svc.start_worker(queues, 2, name)


def _process(svc: Service, sid: int, run_no: int) -> dict[str, Any]:
    path = current_dir(svc.settings.runs_root, sid, run_no) / "process.json"
    try:
        data: dict[str, Any] = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return {}
    return data


def _squeue_state(job_id: str) -> str | None:
    return slurm.job_state(job_id)


def test_a_study_runs_through_slurm_to_its_analysis(slurm_svc: Service) -> None:
    svc = slurm_svc
    sid = svc.submit(surrogate_document(cost_s=0.2))
    study = wait_for(lambda: (s := svc.get(f"/studies/{sid}"))
                     and s["state"] in {"done", "stopped"} and s, 150, "the study to finish")
    assert study["state"] == "done", study
    runs = svc.get(f"/studies/{sid}/runs")
    assert len(runs) == 17 and all(r["state"] == "completed" for r in runs)
    jobs = set()
    for r in runs:
        proc = _process(svc, sid, r["run_no"])
        assert proc["executor"] == "slurm" and proc["state"] == "COMPLETED", proc
        jobs.add(proc["job_id"])
        d = current_dir(svc.settings.runs_root, sid, r["run_no"])
        script = (d / slurm.JOB_SCRIPT).read_text()
        assert "#SBATCH --partition=demdoe" in script and "#SBATCH --ntasks=1" in script
    assert len(jobs) == 17  # one sbatch job per run
    assert svc.get(f"/studies/{sid}/analysis")["status"] == "ok"


def _job_python(run_directory: Path) -> int | None:
    """The pid of the job's ``worker.slurm_job`` process for this run directory."""
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"worker.slurm_job" in argv and str(run_directory).encode() in argv:
            return int(entry.name)
    return None


def test_a_killed_job_is_retried_and_a_cancel_scancels(slurm_svc: Service) -> None:
    svc = slurm_svc
    # two slow runs on one factor: both hold a Slurm CPU, so a retry is the next job
    sid = svc.submit(two_run_document(cost_s=90.0))
    first = wait_for(lambda: (p := _process(svc, sid, 1)) and p.get("state") == "RUNNING"
                     and _job_python(current_dir(svc.settings.runs_root, sid, 1)) and p,
                     90, "run 1's job to run")
    os.kill(_job_python(current_dir(svc.settings.runs_root, sid, 1)) or 0, signal.SIGKILL)
    wait_for(lambda: _squeue_state(first["job_id"]) == "FAILED", 30, "Slurm to see it FAILED")
    # the worker maps FAILED to a retry: a new job for the same run
    second = wait_for(lambda: (p := _process(svc, sid, 1)) and p.get("job_id") != first["job_id"]
                      and p, 60, "run 1 to be submitted again")
    runs = {r["run_no"]: r for r in svc.get(f"/studies/{sid}/runs")}
    assert runs[1]["attempts"] == 2 and runs[1]["state"] in {"running", "queued"}, runs[1]
    r = svc.client.post(f"/studies/{sid}/cancel", headers=svc.headers("alice"))
    assert r.status_code == 200 and r.json()["state"] == "cancelled"
    jobs = [second["job_id"], _process(svc, sid, 2).get("job_id")]
    for job in filter(None, jobs):
        wait_for(lambda job=job: _squeue_state(job) == "CANCELLED", 30, f"job {job} cancelled")
    wait_for(lambda: all(x["state"] == "cancelled" for x in svc.get(f"/studies/{sid}/runs")),
             30, "every run cancelled")
    for n in (1, 2):
        assert _job_python(current_dir(svc.settings.runs_root, sid, n)) is None


def test_an_unknown_partition_is_refused_before_anything_is_submitted(slurm_conf: str) -> None:
    from solver.errors import InputError

    with pytest.raises(InputError) as caught:
        slurm.check_target(slurm.SlurmSettings(partition="no-such-partition"))
    assert caught.value.field == "DEMDOE_SLURM_PARTITION"
    assert "demdoe" in (caught.value.hint or "")
    slurm.check_target(slurm.SlurmSettings(partition="demdoe"))  # the real one passes


def _slurm(*argv: str) -> str:
    res = subprocess.run(list(argv), capture_output=True, text=True, timeout=30, check=True)
    return res.stdout.strip()


def test_a_pending_job_shows_queued_and_keeps_its_lease(slurm_svc: Service) -> None:
    svc = slurm_svc
    cpus = _slurm("sinfo", "-h", "-p", "demdoe", "-o", "%c").split()[0]
    # a job of someone else takes every CPU of the node: ours must wait in Slurm's queue
    blocker = _slurm("sbatch", "--parsable", "-p", "demdoe", "-n", cpus, "-o", "/dev/null",
                     "--wrap", "sleep 120")
    try:
        wait_for(lambda: _squeue_state(blocker) == "RUNNING", 30, "the blocking job to run")
        # the message's Celery limits: 15 s soft, 20 s hard (run limit + 5 s margins)
        sid = svc.submit(two_run_document(cost_s=0.2, time_limit_s=10.0))
        runs = wait_for(lambda: (rs := svc.get(f"/studies/{sid}/runs"))
                        and all(r["scheduler_state"] == "PENDING" and r["scheduler_reason"]
                                for r in rs) and rs,
                        60, "both runs' jobs pending in Slurm, with squeue's reason")
        assert [r["state"] for r in runs] == ["queued", "queued"], runs
        assert all(r["attempts"] == 1 for r in runs), runs
        study = svc.get(f"/studies/{sid}")
        assert study["progress"]["counts"]["queued"] == 2, study["progress"]
        assert study["progress"]["counts"]["running"] == 0, study["progress"]
        held = _process(svc, sid, 1)["job_id"]
        _slurm("scontrol", "hold", held)
    finally:
        _slurm("scancel", blocker)
    # run 2 gets the CPUs and finishes; run 1 stays held, shown queued with the reason
    wait_for(lambda: svc.get(f"/studies/{sid}/runs/2")["state"] == "completed", 60,
             "run 2 to complete")
    run1 = wait_for(lambda: (r := svc.get(f"/studies/{sid}/runs/1"))
                    and r["scheduler_reason"] in {"JobHeldUser", "JobHeldAdmin"} and r, 30,
                    "run 1 held")
    assert run1["state"] == "queued" and run1["scheduler_state"] == "PENDING", run1
    # past several leases and the message's Celery limits: nothing expires, nothing re-sent
    app = sender(svc.settings)
    for _ in range(6):  # 24 s
        time.sleep(svc.settings.lease_s)
        swept = sweeper.sweep(app, svc.settings)
        assert not swept.requeued and not swept.abandoned and not swept.runs, swept
    run1 = svc.get(f"/studies/{sid}/runs/1")
    assert run1["state"] == "queued" and run1["attempts"] == 1, run1
    assert _squeue_state(held) == "PENDING"
    with session_scope(svc.settings.database_url, readonly=True) as s:
        lease = s.scalar(select(Run.lease_expires_at).where(Run.study_id == sid,
                                                            Run.run_no == 1))
    assert lease is not None and lease > utcnow()  # its holder renews it all along
    _slurm("scontrol", "release", held)
    study = wait_for(lambda: (s := svc.get(f"/studies/{sid}"))
                     and s["state"] in {"done", "stopped"} and s, 60, "the study to finish")
    assert study["state"] == "done", study
    run1 = svc.get(f"/studies/{sid}/runs/1")
    assert run1["state"] == "completed" and run1["attempts"] == 1, run1
    assert run1["scheduler_state"] == "COMPLETED", run1
    # the event log saw run 1 claimed, queued in Slurm, running once Slurm started it
    with session_scope(svc.settings.database_url, readonly=True) as s:
        seen = [e.state for e in events.since(s, sid, 0) if e.run_no == 1]
    assert seen == ["running", "queued", "running", "completed"], seen


def _live_jobs(name: str) -> list[str]:
    """The ids of the jobs called ``name`` that Slurm still holds or runs."""
    out = _slurm("squeue", "-h", "-n", name, "-t", "PENDING,CONFIGURING,RUNNING,COMPLETING",
                 "-o", "%i")
    return out.split()


def test_a_killed_watcher_s_job_is_cancelled_and_its_run_submitted_again(
    slurm_svc: Service,
) -> None:
    """``kill -9`` of the pool process watching a running job: the job outlives it (Slurm
    runs it). The worker's main process frees the dead watcher's claim and cancels its job
    at once; the redelivery submits the run again as a new job in ``attempt-2``. The run is
    never computed by two jobs at once and is completed once."""
    svc = slurm_svc
    sid = svc.submit(two_run_document(cost_s=20.0))
    root = svc.settings.runs_root
    first = wait_for(lambda: (p := _process(svc, sid, 1)) and p.get("state") == "RUNNING"
                     and _job_python(current_dir(root, sid, 1)) and p,
                     90, "run 1's job to run")
    with session_scope(svc.settings.database_url, readonly=True) as s:
        token = s.scalar(select(Run.claim_token).where(Run.study_id == sid, Run.run_no == 1))
    assert token is not None
    watcher = int(token.split(".")[1])  # the claim token names its pool process
    mains = [p.pid for p in svc.workers if any(str(a).startswith("sim@") for a in p.args)]
    assert any(str(watcher) in Path(f"/proc/{m}/task/{m}/children").read_text().split()
               for m in mains), "the claim's holder is not a pool process of the worker"
    killed = time.monotonic()
    os.kill(watcher, signal.SIGKILL)
    # the dead watcher's job is cancelled at once, long before its 20 s are up
    wait_for(lambda: first["job_id"] not in _live_jobs(f"demdoe-{sid}-1"), 12,
             "the dead watcher's job to be cancelled")
    assert _squeue_state(first["job_id"]) == "CANCELLED"
    study = wait_for(lambda: (s := svc.get(f"/studies/{sid}"))
                     and s["state"] in {"done", "stopped"} and s, 150, "the study to finish")
    recovered = time.monotonic() - killed
    print(f"\nSlurm watcher's pool process killed: fault to study done {recovered:.1f} s")
    assert study["state"] == "done", study
    with session_scope(svc.settings.database_url, readonly=True) as s:
        runs = {r.run_no: r for r in s.scalars(select(Run).where(Run.study_id == sid))}
    assert svc.completed_counts(sid) == {1: 1, 2: 1}  # each run completed once
    svc.assert_files_hold_the_results(sid)
    assert (runs[1].state, runs[1].attempts, runs[1].tries) == ("completed", 2, 2)
    assert (runs[2].state, runs[2].tries) == ("completed", 1)
    dead = json.loads((run_dir_of(root, sid, 1) / "attempt-1" / "process.json").read_text())
    assert dead["job_id"] == first["job_id"] and dead["state"] == "CANCELLED", dead
    second = _process(svc, sid, 1)
    assert current_dir(root, sid, 1).name == "attempt-2"
    assert second["job_id"] != first["job_id"] and second["state"] == "COMPLETED", second
    assert not _live_jobs(f"demdoe-{sid}-1") and not _live_jobs(f"demdoe-{sid}-2")
    log = (svc.log_dir / "sim.log").read_text(errors="replace")
    assert f"run id {runs[1].id}: its worker process died; claim given up (open)" in log
    assert f"Slurm job {first['job_id']} (RUNNING) outlived its watcher; cancelled" in log


def _running_jobs(sid: int) -> dict[int, list[str]]:
    """Each run's jobs that Slurm is running now (two for one run: computed twice)."""
    return {n: _slurm("squeue", "-h", "-n", f"demdoe-{sid}-{n}", "-t", "RUNNING",
                      "-o", "%i").split() for n in (1, 2)}


def test_a_killed_worker_main_process_strands_no_run_and_no_job(slurm_svc: Service) -> None:
    """``kill -9`` of the simulation worker's main process alone, both runs' jobs running.

    Its pool processes die with it (billiard's children leave when their parent does), so
    no one renews the runs' leases; a new worker is started and the sweeper (called here
    as beat would) re-sends each run when its lease has run out. Each new claim cancels
    the job its dead attempt left in Slurm before it submits its own: no run is computed
    by two jobs at once, and each is completed once."""
    svc = slurm_svc
    sid = svc.submit(two_run_document(cost_s=20.0))
    root = svc.settings.runs_root
    wait_for(lambda: all((p := _process(svc, sid, n)) and p.get("state") == "RUNNING"
                         for n in (1, 2)), 90, "both runs' jobs to run")
    first = {n: _process(svc, sid, n)["job_id"] for n in (1, 2)}
    victim = next(p for p in svc.workers if any(str(a).startswith("sim@") for a in p.args))
    killed = time.monotonic()
    os.kill(victim.pid, signal.SIGKILL)
    victim.wait()
    _slurm_worker(svc, "simulation", "sim2")
    app = sender(svc.settings)
    twice: list[dict[int, list[str]]] = []

    def finished() -> Any:
        running = _running_jobs(sid)
        if any(len(jobs) > 1 for jobs in running.values()):
            twice.append(running)
        sweeper.sweep(app, svc.settings)
        s = svc.get(f"/studies/{sid}")
        return s["state"] in {"done", "stopped"} and s

    study = wait_for(finished, 150, "the study to finish", step=0.5)
    print(f"\nSlurm worker's main process killed: fault to study done "
          f"{time.monotonic() - killed:.1f} s")
    assert study["state"] == "done", study
    assert not twice, twice
    with session_scope(svc.settings.database_url, readonly=True) as s:
        runs = {r.run_no: r for r in s.scalars(select(Run).where(Run.study_id == sid))}
    assert svc.completed_counts(sid) == {1: 1, 2: 1}
    svc.assert_files_hold_the_results(sid)
    for n, run in runs.items():
        assert (run.state, run.tries) == ("completed", 2), (n, run.state, run.tries)
        dead = json.loads((run_dir_of(root, sid, n) / "attempt-1" / "process.json")
                          .read_text())
        assert dead["job_id"] == first[n] and dead["state"] == "CANCELLED", dead
        assert _squeue_state(first[n]) == "CANCELLED"
        assert _process(svc, sid, n)["state"] == "COMPLETED"
        assert not _live_jobs(f"demdoe-{sid}-{n}")


# The test's stand-in for beat calls the sweeper this often.
SWEEP_STEP_S = 0.5


def _computing(run_directory: Path) -> bool:
    """Whether the run's job is in its point's computation: its ``worker.slurm_job``
    process sleeps in the surrogate's cost (``time.sleep``: the kernel's wait channel is a
    nanosleep), past reading its inputs and importing (Slurm says RUNNING from the job's
    start)."""
    pid = _job_python(run_directory)
    try:
        return pid is not None and "nanosleep" in Path(f"/proc/{pid}/wchan").read_text()
    except OSError:
        return False


def _orphaned_study(svc: Service) -> tuple[int, dict[int, str]]:
    """A two-run study of 120 s runs, both runs' jobs computing, then ``kill -9`` of the
    simulation worker's main process: its watchers die with it and the jobs, which Slurm
    runs, outlive them. The study's id and each run's job."""
    sid = svc.submit(two_run_document(cost_s=120.0))
    wait_for(lambda: all((p := _process(svc, sid, n)) and p.get("state") == "RUNNING"
                         and _computing(current_dir(svc.settings.runs_root, sid, n))
                         for n in (1, 2)), 90, "both runs' jobs to compute")
    jobs = {n: _process(svc, sid, n)["job_id"] for n in (1, 2)}
    victim = next(p for p in svc.workers if p.poll() is None
                  and any(str(a).startswith("sim") and "@" in str(a) for a in p.args))
    os.kill(victim.pid, signal.SIGKILL)
    victim.wait()
    assert all(_squeue_state(j) == "RUNNING" for j in jobs.values())  # they outlive it
    return sid, jobs


def _orphan_bound(svc: Service) -> float:
    """How soon the sweeper cancels a job whose claim is gone: a watcher that died silently
    holds its run until its lease runs out (a cancel, an abandonment or a delete closes the
    claim at once), then the next sweep round, plus 10 s for squeue and scancel on a loaded
    machine."""
    return svc.settings.lease_s + 2 * SWEEP_STEP_S + 10.0


def _swept_until_gone(svc: Service, sid: int, settings: Settings | None = None,
                      ) -> tuple[sweeper.Swept, float]:
    """Call the sweeper as beat would (with ``settings``: that beat's), until no job of the
    study is left in Slurm within :func:`_orphan_bound`; what the rounds did and the time
    taken."""
    settings = settings or svc.settings
    app = sender(settings)
    total = sweeper.Swept()
    began = time.monotonic()

    def gone() -> bool:
        swept = sweeper.sweep(app, settings)
        total.jobs_cancelled += swept.jobs_cancelled
        total.abandoned += swept.abandoned
        total.requeued += swept.requeued
        return not any(_live_jobs(f"demdoe-{sid}-{n}") for n in (1, 2))

    wait_for(gone, _orphan_bound(svc), "the orphaned jobs to be cancelled", step=SWEEP_STEP_S)
    return total, time.monotonic() - began


def test_a_cancelled_study_s_job_whose_watcher_died_is_cancelled_by_the_sweeper(
    slurm_svc: Service, monkeypatch: pytest.MonkeyPatch,
) -> None:
    """``kill -9`` of the simulation worker's main process (its watchers die with it), both
    runs' jobs running; then the study is cancelled. No claim will ever come for its runs,
    so no claim cancels the jobs: the sweeper (called here as beat would, with the Slurm
    backend enabled) finds their runs no longer held by the jobs' claims and cancels them,
    within :func:`_orphan_bound` (the jobs would otherwise compute their 120 s)."""
    svc = slurm_svc
    monkeypatch.setenv("DEMDOE_SLURM_ENABLED", "1")
    sid, jobs = _orphaned_study(svc)
    r = svc.client.post(f"/studies/{sid}/cancel", headers=svc.headers("alice"))
    assert r.status_code == 200 and r.json()["state"] == "cancelled"
    swept, took = _swept_until_gone(svc, sid)
    print(f"\nSlurm orphaned jobs of a cancelled study: cancel to jobs gone {took:.1f} s "
          f"(bound {_orphan_bound(svc):.1f} s)")
    assert sorted(swept.jobs_cancelled) == sorted(jobs.values()), swept
    for job in jobs.values():
        wait_for(lambda job=job: _squeue_state(job) == "CANCELLED", 30, f"job {job} CANCELLED")
    _slurm_worker(svc, "simulation", "sim3")  # for any test after this one


def test_an_abandoned_run_s_job_whose_watcher_died_is_cancelled_by_the_sweeper(
    slurm_svc: Service, monkeypatch: pytest.MonkeyPatch,
) -> None:
    """``kill -9`` of the simulation worker's main process, both runs' jobs running on
    their first attempt. The sweeper is that of a beat allowing no retry
    (``max_retries`` = 0): the silent attempt was each run's last, so when the leases run
    out the sweeper abandons both runs, and in the same round cancels their jobs, whose
    claims are now gone (they would otherwise compute their 120 s)."""
    svc = slurm_svc
    monkeypatch.setenv("DEMDOE_SLURM_ENABLED", "1")
    sid, jobs = _orphaned_study(svc)
    one_try = svc.settings.model_copy(update={"max_retries": 0})
    swept, took = _swept_until_gone(svc, sid, one_try)
    print(f"\nSlurm orphaned jobs of abandoned runs: worker killed to jobs gone {took:.1f} s "
          f"(bound {_orphan_bound(svc):.1f} s)")
    assert sorted(swept.abandoned) == [(sid, 1), (sid, 2)] and not swept.requeued, swept
    assert sorted(swept.jobs_cancelled) == sorted(jobs.values()), swept
    for n, job in jobs.items():
        wait_for(lambda job=job: _squeue_state(job) == "CANCELLED", 30, f"job {job} CANCELLED")
        run = svc.get(f"/studies/{sid}/runs/{n}")
        assert run["state"] == "abandoned" and "no attempts left" in run["reason"], run
    _slurm_worker(svc, "simulation", "sim4")  # for any test after this one


def test_a_deleted_study_s_jobs_whose_watchers_died_are_cancelled_by_the_sweeper(
    slurm_svc: Service, monkeypatch: pytest.MonkeyPatch,
) -> None:
    """``kill -9`` of the simulation worker's main process, both runs' jobs running; then
    the study is deleted (its rows and its run directories, the jobs' work directories,
    are gone). The sweeper finds no claim holding the jobs and cancels them."""
    svc = slurm_svc
    monkeypatch.setenv("DEMDOE_SLURM_ENABLED", "1")
    sid, jobs = _orphaned_study(svc)
    r = svc.client.delete(f"/studies/{sid}", headers=svc.headers("alice"))
    assert r.status_code == 204, r.text
    assert svc.client.get(f"/studies/{sid}", headers=svc.headers("alice")).status_code == 404
    assert not run_dir_of(svc.settings.runs_root, sid, 1).exists()
    swept, took = _swept_until_gone(svc, sid)
    print(f"\nSlurm orphaned jobs of a deleted study: delete to jobs gone {took:.1f} s "
          f"(bound {_orphan_bound(svc):.1f} s)")
    assert sorted(swept.jobs_cancelled) == sorted(jobs.values()), swept
    for job in jobs.values():
        wait_for(lambda job=job: _squeue_state(job) == "CANCELLED", 30, f"job {job} CANCELLED")
    _slurm_worker(svc, "simulation", "sim5")  # for any test after this one
