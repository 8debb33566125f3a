"""The ``slurm`` execution backend: each run is one ``sbatch`` job; the worker only submits,
watches and cancels.

Why: a Celery worker that runs LIGGGHTS itself holds its node's cores for the whole run; on
a cluster the scheduler already owns the cores. With ``DEMDOE_SLURM_ENABLED=1`` the task
writes the run's inputs (study document and point) into the run directory, submits a batch
job that runs :mod:`worker.slurm_job` there on the run's MPI ranks, polls ``squeue`` (and
``sacct`` once the job has left squeue), and ``scancel``\\s it when the run is cancelled or
its time is up. One small worker thus drives a whole cluster.

States map onto the run's outcome (:class:`worker.procgroup.Outcome`, the same one the local
executor returns):

- PENDING, CONFIGURING, ... -> the run waits: stored on the run (``scheduler_state`` and
  squeue's reason) and shown ``queued`` until Slurm starts the job; RUNNING -> running;
- COMPLETED -> the job's own result or error files (a run that failed in LIGGGHTS failed);
- FAILED, NODE_FAIL, BOOT_FAIL, OUT_OF_MEMORY, PREEMPTED -> crashed, so it is retried;
- TIMEOUT, DEADLINE, and CANCELLED by someone else -> failed for good, with the reason.

A job outlives its watcher: Slurm, not the Celery pool process, runs it, so a watcher
killed with ``kill -9`` (or its whole worker) leaves the job computing. The run itself is
not lost (the worker's main process frees the dead watcher's claim, ``worker/lost.py``, or
its lease runs out and the sweeper re-sends it), but the next claim would submit a second
job beside the first: the same point computed twice at once, on cores the cluster counts
against the owner. So the dead attempt's job is cancelled and the run submitted again as a
new job in its new attempt directory (:func:`cancel_stale_jobs`): by the main process the
moment its pool process died, and by every claim before it submits (which also covers a
whole worker killed). The job is not adopted by the new claim: a job that ended while no
one watched it cannot be told from one whose outcome was already stored and retried, and
each attempt directory stays one claim's own. A run that is never claimed again (its study
cancelled or deleted, the run abandoned) gets no such claim: beat's sweeper cancels every
live job under the runs root whose run is no longer held by that job's claim
(:func:`cancel_orphans`), so no orphaned job runs on to its ``--time``.

Settings (environment, ``DEMDOE_SLURM_*``): partition, account, poll interval, the Python
that runs the job on the compute nodes, extra sbatch options. The Slurm commands read
``SLURM_CONF`` as usual. The shared run directory must be visible to worker and nodes.
"""

from __future__ import annotations

import json
import logging
import math
import shlex
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from celery.worker.request import Request
from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from solver.errors import InputError
from store.rundirs import attempt_of, attempts_on_disk
from store.settings import Settings
from store.states import SCHEDULER_WAITING
from worker import procgroup

JOB_INPUT = "slurm-job.json"
JOB_SCRIPT = "slurm-job.sh"
JOB_OUTPUT = "slurm-job.out"

log = logging.getLogger("demdoe.worker")

WAITING = set(SCHEDULER_WAITING)  # the run is shown queued (store.states.shown_state)
ACTIVE = {"RUNNING", "COMPLETING", "STAGE_OUT", "SIGNALING"}
RETRY = {"FAILED", "NODE_FAIL", "BOOT_FAIL", "OUT_OF_MEMORY", "PREEMPTED"}
ABANDON = {"TIMEOUT", "DEADLINE", "CANCELLED", "REVOKED"}


class SlurmSettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="DEMDOE_SLURM_", env_file=None,
                                      extra="ignore")

    enabled: bool = Field(default=False, description="run each point as an sbatch job")
    partition: str | None = Field(default=None, description="sbatch --partition")
    account: str | None = Field(default=None, description="sbatch --account")
    poll_s: float = Field(default=2.0, gt=0, description="squeue/sacct polling interval")
    python: str = Field(default=sys.executable, description="the Python on the nodes")
    extra_args: str = Field(default="", description="more sbatch options (shell words)")


def watcher_request(settings: Settings) -> type[Request]:
    """The Celery request class of the simulation task when runs are Slurm jobs.

    Why: the run's message carries Celery limits sized for the run itself (its fidelity's
    time limit plus a margin); a watcher whose job waits in Slurm's queue would be killed by
    them before the job even starts. With Slurm the run's limit counts from the job's start
    (:func:`execute`) and Slurm's ``--time`` bounds the job; Celery's limits only guard a
    stuck watcher, so they sit just under the broker's visibility timeout (which must stay
    above them, or Redis would hand the run to a second worker). A cluster whose queue
    holds jobs for longer needs a larger ``DEMDOE_VISIBILITY_TIMEOUT_S``.
    """
    vt = settings.broker_visibility_timeout_s
    margin = max(1.0, min(settings.soft_margin_s, vt / 10))
    limits = (vt - margin, vt - 2 * margin)  # (hard, soft), as Celery's ``timelimit``

    class SlurmWatcherRequest(Request):
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            self.time_limits = limits

    return SlurmWatcherRequest


class SlurmError(RuntimeError):
    """A Slurm command failed (not the run): named command and its message."""


def _cmd(*argv: str, timeout: float = 30.0) -> str:
    exe = shutil.which(argv[0])
    if exe is None:
        raise SlurmError(f"{argv[0]} is not on PATH (install Slurm's client commands)")
    res = subprocess.run([exe, *argv[1:]], capture_output=True, text=True, timeout=timeout)
    if res.returncode != 0:
        raise SlurmError(f"{' '.join(argv[:2])}: {(res.stderr or res.stdout).strip()}")
    return res.stdout


def backend_cores(backend: object, point: dict[str, float]) -> int:
    """The MPI ranks a backend's run of ``point`` wants (1 for a backend without ranks)."""
    cores = getattr(backend, "cores", None)
    return int(cores(point)) if callable(cores) else 1


def check_target(cfg: SlurmSettings) -> None:
    """Refuse a partition or account Slurm does not know, before anything is submitted.

    Raises InputError naming the setting (DEMDOE_SLURM_PARTITION / _ACCOUNT).
    """
    if cfg.partition:
        known = _cmd("sinfo", "-h", "-o", "%R").split()
        if cfg.partition not in known:
            raise InputError(f"Slurm has no partition {cfg.partition!r}",
                             field="DEMDOE_SLURM_PARTITION", hint=f"one of {', '.join(known)}")
    if cfg.account:
        # sbatch --test-only checks the account against the association table
        try:
            _cmd("sbatch", "--test-only", f"--account={cfg.account}",
                 *(["--partition", cfg.partition] if cfg.partition else []),
                 "--wrap", "true")
        except SlurmError as err:
            raise InputError(f"Slurm refuses account {cfg.account!r}: {err}",
                             field="DEMDOE_SLURM_ACCOUNT") from None


def job_script(cfg: SlurmSettings, run_dir: Path, *, cores: int, time_limit_s: float,
               name: str) -> str:
    """The batch script of one run: its ranks, time, partition, account; the job itself."""
    minutes = max(1, math.ceil(time_limit_s / 60.0))
    lines = [
        "#!/bin/bash",
        f"#SBATCH --job-name={name}",
        "#SBATCH --nodes=1-" + str(max(1, cores)),
        f"#SBATCH --ntasks={cores}",
        f"#SBATCH --time={minutes}",
        f"#SBATCH --output={run_dir / JOB_OUTPUT}",
        f"#SBATCH --chdir={run_dir}",
        "#SBATCH --no-requeue",
    ]
    if cfg.partition:
        lines.append(f"#SBATCH --partition={cfg.partition}")
    if cfg.account:
        lines.append(f"#SBATCH --account={cfg.account}")
    lines += [
        # the job's Python runs the backend; LIGGGHTS' mpirun takes its ranks from the
        # allocation
        f"exec {shlex.quote(cfg.python)} -m worker.slurm_job {shlex.quote(str(run_dir))}",
        "",
    ]
    return "\n".join(lines)


def submit(cfg: SlurmSettings, run_dir: Path, document: dict[str, Any],
           point: dict[str, float], *, cores: int, time_limit_s: float, name: str,
           variant: dict[str, Any] | None = None) -> str:
    """Write the job's inputs and script into the run directory and sbatch it; the job id."""
    run_dir.mkdir(parents=True, exist_ok=True)
    for stale in (procgroup.RESULT, procgroup.ERROR, JOB_OUTPUT):
        (run_dir / stale).unlink(missing_ok=True)
    (run_dir / JOB_INPUT).write_text(json.dumps({"document": document, "point": point,
                                                     "variant": variant}))
    script = run_dir / JOB_SCRIPT
    script.write_text(job_script(cfg, run_dir, cores=cores, time_limit_s=time_limit_s,
                                 name=name))
    out = _cmd("sbatch", "--parsable", *shlex.split(cfg.extra_args), str(script))
    return out.strip().split(";")[0]


def job_status(job_id: str) -> tuple[str, str | None] | None:
    """The job's state and squeue's reason for it (``squeue``; ``sacct`` once the job has
    left the queue, without a reason), or None when Slurm knows no such job."""
    rows = _cmd("squeue", "-h", "-t", "all", "-j", job_id, "-o", "%T|%r").split("\n")
    for row in rows:
        state, _, reason = row.strip().partition("|")
        if state:
            return state.upper(), (reason if reason and reason != "None" else None)
    try:
        done = _cmd("sacct", "-n", "-X", "-P", "-j", job_id, "-o", "State").split()
    except SlurmError:
        return None
    # "CANCELLED by 1000" -> CANCELLED
    return (done[0].split()[0].upper(), None) if done else None


def job_state(job_id: str) -> str | None:
    """The job's state alone (see :func:`job_status`)."""
    status = job_status(job_id)
    return status[0] if status else None


def cancel(job_id: str) -> None:
    _cmd("scancel", job_id)


def live_jobs_under(root: Path) -> list[tuple[str, str, tuple[int, int, int]]]:
    """The Slurm jobs still held or running whose work directory is an attempt directory
    under ``root``: ``(job_id, state, (study_id, run_no, attempt))`` each.

    Why the work directory: the job's ``--chdir`` is its attempt's directory, which names
    the claim that submitted it; jobs of anyone else (another deployment, a user's own)
    are never under this service's runs root.
    """
    rows = _cmd("squeue", "-h", "-t", ",".join(sorted(WAITING | ACTIVE)),
                "-o", "%i|%T|%Z").splitlines()
    found: list[tuple[str, str, tuple[int, int, int]]] = []
    for row in rows:
        job_id, _, rest = row.strip().partition("|")
        state, _, workdir = rest.partition("|")
        key = attempt_of(root, Path(workdir)) if workdir else None
        if job_id and key is not None:
            found.append((job_id, state.upper(), key))
    return found


def cancel_orphans(root: Path, held: Callable[[set[tuple[int, int, int]]],
                                              set[tuple[int, int, int]]]) -> list[str]:
    """Cancel every live job under ``root`` whose run is no longer held by the claim that
    submitted it; the ids cancelled.

    ``held(keys)`` answers which ``(study_id, run_no, attempt)`` are still held by that
    attempt's claim (the store's view). Why: a job outlives its watcher; when the run is
    then never claimed again (its study cancelled or deleted, the run abandoned after its
    attempts) no claim's :func:`cancel_stale_jobs` ever sees the job, which would compute
    to its ``--time``. The sweeper calls this each round.
    """
    jobs = live_jobs_under(root)
    still = held({key for _, _, key in jobs}) if jobs else set()
    cancelled: list[str] = []
    for job_id, state, key in jobs:
        if key in still:
            continue
        try:
            cancel(job_id)
        except (SlurmError, OSError, subprocess.SubprocessError) as err:
            log.warning("Slurm job %s of study %s run %s attempt %s not cancelled: %s",
                        job_id, *key, err)
            continue
        log.warning("Slurm job %s (%s) of study %s run %s attempt %s: its claim is gone; "
                    "cancelled", job_id, state, *key)
        cancelled.append(job_id)
    return cancelled


def cancel_stale_jobs(run_directory: Path, below: int) -> list[str]:
    """Cancel the Slurm jobs of the run's attempts numbered below ``below`` that Slurm
    still holds or runs; the ids cancelled.

    Why: an attempt whose watcher died leaves its job behind (see the module's docstring);
    a claim calls this before it submits, so the run never has two jobs at once. Each
    cancelled attempt's ``process.json`` says so, for a post-mortem. A Slurm command that
    fails is logged and skipped: the job's ``--time`` still bounds it.
    """
    cancelled: list[str] = []
    for k, attempt in attempts_on_disk(run_directory):
        if k >= below:  # a later claim's job is its holder's, never a dead one's
            break
        try:
            info = json.loads((attempt / procgroup.PROCESS).read_text())
        except (OSError, ValueError):
            continue
        job_id = info.get("job_id") if isinstance(info, dict) else None
        if info.get("executor") != "slurm" or not isinstance(job_id, str):
            continue
        try:
            status = job_status(job_id)
            if status is None or status[0] not in WAITING | ACTIVE:
                continue
            cancel(job_id)
        except (SlurmError, OSError, subprocess.SubprocessError) as err:
            log.warning("%s: Slurm job %s of a dead attempt not cancelled: %s",
                        attempt, job_id, err)
            continue
        procgroup._write_json_atomic(
            attempt / procgroup.PROCESS,
            {**info, "state": "CANCELLED",
             "reason": "its watcher died; cancelled before the run was submitted again"})
        log.warning("%s: Slurm job %s (%s) outlived its watcher; cancelled", attempt,
                    job_id, status[0])
        cancelled.append(job_id)
    return cancelled


def outcome_of(state: str, run_dir: Path, duration: float, job_id: str) -> procgroup.Outcome:
    """The run's outcome for a job that has ended in ``state``."""
    tail = procgroup.tail(run_dir / JOB_OUTPUT)
    if state == "COMPLETED":
        return procgroup._read_outcome(run_dir, 0, duration)
    if state in RETRY:
        return procgroup.Outcome("crashed", duration, retryable=True, log_tail=tail,
                                 message=f"Slurm job {job_id} ended {state}; retried")
    reason = {"TIMEOUT": "reached its Slurm time limit",
              "DEADLINE": "passed its Slurm deadline",
              "CANCELLED": "was cancelled in Slurm (not by demdoe)"}.get(state, f"ended {state}")
    return procgroup.Outcome("error", duration, retryable=False, log_tail=tail,
                             message=f"Slurm job {job_id} {reason}")


def execute(
    document: dict[str, Any],
    point: dict[str, float],
    run_dir: Path,
    *,
    cores: int,
    time_limit_s: float,
    should_stop: Callable[[], bool],
    name: str = "demdoe-run",
    cfg: SlurmSettings | None = None,
    on_state: Callable[[str, str | None], None] | None = None,
    variant: dict[str, Any] | None = None,
) -> procgroup.Outcome:
    """Run one point as a Slurm job and wait for it; the same contract as
    :func:`worker.procgroup.execute` (cancel and time limit end the job with scancel).

    ``on_state(state, reason)`` hears every change of the job's Slurm state or squeue
    reason (the task stores it on the run, which is shown queued while the job waits).
    The time limit counts from the job's start: time pending in Slurm's queue is not the
    run's, and the holder (``should_stop``) renews the run's lease all along.
    """
    cfg = cfg or SlurmSettings()
    start = time.monotonic()
    try:
        job_id = submit(cfg, run_dir, document, point, cores=cores,
                        time_limit_s=time_limit_s, name=name, variant=variant)
    except SlurmError as err:
        return procgroup.Outcome("crashed", 0.0, message=str(err), retryable=True)
    procgroup._write_json_atomic(run_dir / procgroup.PROCESS,
                                {"executor": "slurm", "job_id": job_id, "state": "PENDING"})
    last: tuple[str, str | None] | None = None
    unknown = 0
    running_since: float | None = None  # the time limit counts from the job's start
    try:
        while True:
            try:
                status = job_status(job_id)
            except SlurmError:
                status = None
            duration = time.monotonic() - start
            if status is None:
                unknown += 1
                if unknown * cfg.poll_s > 120:
                    return procgroup.Outcome("crashed", duration, retryable=True,
                                             message=f"Slurm lost job {job_id}")
            else:
                unknown = 0
                state, reason = status
                if state in ACTIVE and running_since is None:
                    running_since = time.monotonic()
                if status != last:
                    last = status
                    procgroup._write_json_atomic(
                        run_dir / procgroup.PROCESS,
                        {"executor": "slurm", "job_id": job_id, "state": state,
                         "reason": reason})
                    if on_state is not None:
                        on_state(state, reason)
                if state not in WAITING | ACTIVE:
                    return outcome_of(state, run_dir, duration, job_id)
            if should_stop():
                cancel(job_id)
                return procgroup.Outcome("cancelled", duration, message="cancelled")
            if running_since is not None and time.monotonic() - running_since > time_limit_s:
                cancel(job_id)
                return procgroup.Outcome(
                    "timeout", duration, log_tail=procgroup.tail(run_dir / JOB_OUTPUT),
                    message=f"time limit of {time_limit_s:g} s exceeded; job {job_id} "
                    "was cancelled")
            time.sleep(cfg.poll_s)
    except BaseException:  # Celery's soft limit, a worker shutting down: do not leave the job
        cancel(job_id)
        raise
