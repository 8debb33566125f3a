"""Running a simulation in its own process group, so one signal stops all of it.

The run executes in a forked child that becomes a session leader (its own process group)
before doing anything else; the solver it starts (LIGGGHTS) inherits the group. Cancelling,
a time limit, or the worker dying all end in ``killpg`` of that group: nothing is left
running. The child asks the kernel to signal it when its parent dies (``PR_SET_PDEATHSIG``)
and answers by killing its group, which covers ``kill -9`` of the worker process too.

Forking (instead of starting a new interpreter) keeps a short run short: the child already
has numpy and the backend imported.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import signal
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from solver.errors import SimulationError
from solver.textfiles import log_tail

PR_SET_PDEATHSIG = 1
# The run directory belongs to the simulation (the DEM model writes its own result.json
# there); the worker's hand-over files carry a prefix of their own.
RESULT = "worker-outcome.json"
ERROR = "worker-error.json"
PROCESS = "process.json"
RUNNER_LOG = "runner.log"

Kind = Literal["ok", "error", "cancelled", "timeout", "crashed"]


@dataclass(frozen=True)
class Outcome:
    kind: Kind
    duration_s: float
    result: dict[str, float] | None = None
    message: str = ""
    log_tail: str = ""
    retryable: bool = False


def _write_json_atomic(path: Path, data: dict[str, Any]) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=2), encoding="utf-8")
    os.replace(tmp, path)


def _child_setup(parent: int, run_dir: Path) -> None:
    os.setsid()
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    signal.signal(signal.SIGTERM, lambda *_: os.killpg(0, signal.SIGKILL))
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    if os.getppid() != parent:  # the parent died before the death signal was armed
        os._exit(70)
    fd = os.open(run_dir / RUNNER_LOG, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)
    sys.stdout = os.fdopen(1, "w", buffering=1)
    sys.stderr = os.fdopen(2, "w", buffering=1)


def _child_main(job: Callable[[Path], dict[str, float]], run_dir: Path) -> int:
    try:
        result = job(run_dir)
        _write_json_atomic(run_dir / RESULT, {"responses": result})
        return 0
    except SimulationError as err:
        _write_json_atomic(
            run_dir / ERROR,
            {"message": err.one_line(), "log_tail": err.log_tail, "retryable": err.retryable},
        )
        return 0
    except BaseException as err:  # a bug or an unexpected failure: keep its traceback
        traceback.print_exc()
        _write_json_atomic(
            run_dir / ERROR,
            {"message": f"{type(err).__name__}: {err}", "log_tail": "", "retryable": False},
        )
        return 1


def tail(path: Path, chars: int = 4000) -> str:
    return log_tail(path, lines=200, max_chars=chars)


def kill_group(pgid: int) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(pgid, signal.SIGKILL)


def group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def execute(
    job: Callable[[Path], dict[str, float]],
    run_dir: Path,
    *,
    time_limit_s: float,
    should_stop: Callable[[], bool],
    poll_s: float,
) -> Outcome:
    """Run ``job(run_dir)`` in a new process group and wait, stopping it when asked.

    ``should_stop`` is polled every ``poll_s`` (the database's cancel flag); an exception
    raised while waiting (Celery's soft time limit) kills the group before propagating.
    """
    run_dir.mkdir(parents=True, exist_ok=True)
    for stale in (RESULT, ERROR):
        (run_dir / stale).unlink(missing_ok=True)
    parent = os.getpid()
    start = time.monotonic()
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - runs in the child
        code = 70
        try:
            _child_setup(parent, run_dir)
            code = _child_main(job, run_dir)
        finally:
            os._exit(code)
    _write_json_atomic(
        run_dir / PROCESS,
        {"pgid": pid, "pid": pid, "supervisor_pid": parent, "host": os.uname()[1]},
    )
    status: int | None = None
    stopped: Kind | None = None
    try:
        while True:
            done, st = os.waitpid(pid, os.WNOHANG)
            if done:
                status = st
                break
            if time.monotonic() - start > time_limit_s:
                stopped = "timeout"
            elif should_stop():
                stopped = "cancelled"
            if stopped:
                kill_group(pid)
                os.waitpid(pid, 0)
                break
            time.sleep(poll_s)
    finally:
        if status is None and stopped is None:  # interrupted (soft time limit): clean up
            kill_group(pid)
            with contextlib.suppress(ChildProcessError):
                os.waitpid(pid, 0)
        kill_group(pid)  # anything the run left behind in its group
    duration = time.monotonic() - start
    if stopped == "cancelled":
        return Outcome("cancelled", duration, message="cancelled")
    if stopped == "timeout":
        return Outcome(
            "timeout",
            duration,
            message=f"time limit of {time_limit_s:g} s exceeded; the run was stopped",
            log_tail=tail(run_dir / RUNNER_LOG),
        )
    return _read_outcome(run_dir, status or 0, duration)


def _read_outcome(run_dir: Path, status: int, duration: float) -> Outcome:
    res = run_dir / RESULT
    if res.is_file():
        data = json.loads(res.read_text(encoding="utf-8"))
        return Outcome("ok", duration, result={k: float(v) for k, v in data["responses"].items()})
    err = run_dir / ERROR
    if err.is_file():
        data = json.loads(err.read_text(encoding="utf-8"))
        log = str(data.get("log_tail") or "") or tail(run_dir / RUNNER_LOG)
        return Outcome(
            "error",
            duration,
            message=str(data["message"]),
            log_tail=log,
            retryable=bool(data.get("retryable", False)),
        )
    if os.WIFSIGNALED(status):
        how = f"killed by signal {os.WTERMSIG(status)}"
    else:
        how = f"exit status {os.WEXITSTATUS(status)}"
    return Outcome(
        "crashed",
        duration,
        message=f"the run's process ended without a result ({how})",
        log_tail=tail(run_dir / RUNNER_LOG),
        retryable=True,
    )
