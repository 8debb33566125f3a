"""The one place that starts LIGGGHTS processes.

Every run gets its own process group, so that a timeout or a cancelled study kills LIGGGHTS
and anything it started (mpirun and its ranks) instead of leaving orphans on a worker. A run
that "finished" is only a success if its log says so: LIGGGHTS can exit 0 after printing NaN
forces or losing atoms, and then the numbers after it are worthless.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from solver.dem import guard
from solver.dem.binary import liggghts_binary
from solver.errors import SimulationError
from solver.textfiles import log_tail

_PR_SET_PDEATHSIG = 1  # linux/prctl.h

TAIL_LINES = 50
_POLL_S = 0.05
_TERM_GRACE_S = 2.0
_ERROR_RE = re.compile(r"^ERROR\b.*$", re.MULTILINE)
_LOST_RE = re.compile(r"^(?:WARNING|ERROR)\b.*Lost atoms.*$", re.MULTILINE)
_NAN_RE = re.compile(r"(?<![\w.])[-+]?(?:nan|inf)(?![\w.])", re.IGNORECASE)
_THERMO_START_RE = re.compile(r"^\s*Step\s")
_THERMO_END_RE = re.compile(r"^\s*Loop time\b")


@dataclass(frozen=True)
class RunOutcome:
    """A LIGGGHTS run that finished and whose log shows no failure."""

    exit_code: int
    wall_time_s: float
    log_path: Path
    workdir: Path


class LiggghtsFailed(SimulationError):
    """LIGGGHTS ran and failed: an ERROR, a non-zero exit, lost atoms, NaN in thermo output."""


class RunTimedOut(SimulationError):
    """The run exceeded its wall-time budget and was killed."""


class RunCancelled(SimulationError):
    """The run was cancelled from outside (study cancelled, worker shutting down)."""


def run_liggghts(
    deck: Path,
    workdir: Path,
    *,
    timeout_s: float,
    binary: Path | None = None,
    log_name: str = "log.liggghts",
    cancel: threading.Event | None = None,
    launcher: Sequence[str] = (),
    allow_lost_atoms: bool = False,
) -> RunOutcome:
    """Run ``binary -in deck -log log_name`` in ``workdir`` and check its log.

    ``launcher`` prefixes the command (``["mpirun", "-np", "2"]`` for the MPI build); such a
    run goes through :mod:`solver.dem.guard`, which ends every rank with the run.
    ``allow_lost_atoms`` is for decks that let particles leave through open walls on purpose.
    Screen output goes to ``<log_name>.screen`` next to the log: it is where a crash before
    the log opens, or an error on a rank other than 0, shows up.
    """
    if timeout_s <= 0:
        raise SimulationError(
            f"timeout must be positive, got {timeout_s}", field="timeout_s", retryable=False
        )
    deck = Path(deck).resolve()
    if not deck.is_file():
        raise SimulationError(f"deck {deck} does not exist", field="deck", retryable=False)
    exe = binary if binary is not None else liggghts_binary()
    workdir = Path(workdir).resolve()
    workdir.mkdir(parents=True, exist_ok=True)
    log_path = workdir / log_name
    screen_path = workdir / f"{log_name}.screen"
    for stale in (log_path, screen_path):
        stale.unlink(missing_ok=True)

    cmd = [str(exe), "-in", str(deck), "-log", log_name]
    if launcher and shutil.which(launcher[0]) is None:
        raise SimulationError(
            f"the MPI launcher {launcher[0]!r} is not on PATH", field="DEMDOE_MPIRUN",
            hint="install OpenMPI (scripts/setup.sh does with the MPI build) or set "
            "DEMDOE_MPIRUN", retryable=False)
    if launcher:  # mpirun's ranks would outlive a killed mpirun: run them under the guard
        cmd = [sys.executable, str(Path(guard.__file__)), *launcher, *cmd]
    start = time.monotonic()
    with screen_path.open("wb") as screen:
        try:
            proc = subprocess.Popen(
                cmd,
                cwd=workdir,
                stdin=subprocess.DEVNULL,
                stdout=screen,
                stderr=subprocess.STDOUT,
                start_new_session=True,
                preexec_fn=_die_with_parent,
            )
        except OSError as err:
            raise SimulationError(
                f"cannot start LIGGGHTS ({cmd[0]}): {err}",
                field="liggghts.binary",
                hint="run bash scripts/setup.sh, or set DEMDOE_LIGGGHTS",
                retryable=False,
            ) from err
        stop = _wait(proc, start, timeout_s, cancel)
    wall = time.monotonic() - start

    if stop == "timeout":
        raise RunTimedOut(
            f"LIGGGHTS exceeded {timeout_s:g} s and was killed",
            field="timeout_s",
            log_tail=_tail(log_path, screen_path),
            retryable=True,
        )
    if stop == "cancel":
        raise RunCancelled(
            "LIGGGHTS run cancelled", log_tail=_tail(log_path, screen_path), retryable=False
        )
    _check(proc.returncode, log_path, screen_path, allow_lost_atoms)
    return RunOutcome(
        exit_code=proc.returncode, wall_time_s=wall, log_path=log_path, workdir=workdir
    )


def _wait(
    proc: subprocess.Popen[bytes],
    start: float,
    timeout_s: float,
    cancel: threading.Event | None,
) -> str:
    """Wait for the process; kill its whole group on timeout or cancel. Returns why it ended."""
    while True:
        try:
            proc.wait(timeout=_POLL_S)
            return "exit"
        except subprocess.TimeoutExpired:
            pass
        if cancel is not None and cancel.is_set():
            _kill_group(proc)
            return "cancel"
        if time.monotonic() - start > timeout_s:
            _kill_group(proc)
            return "timeout"


def _die_with_parent() -> None:
    """Ask the kernel to SIGKILL LIGGGHTS when the process that started it dies.

    LIGGGHTS runs in its own session (so a timeout can kill its whole group), which takes it
    out of its caller's process group: when a worker kills the caller's group (a cancelled
    or timed-out run, a worker shut down), LIGGGHTS would live on as an orphan. Linux's
    parent-death signal closes that gap; elsewhere it is a no-op.
    """
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):
        pass


def _kill_group(proc: subprocess.Popen[bytes]) -> None:
    """SIGTERM the process group (mpirun forwards it), SIGKILL whatever is left after a grace.

    The group is killed even when the leader exits at once: ranks or helpers it started may
    still be running, and nothing of a cancelled run may survive it.
    """
    pgid = proc.pid  # start_new_session made the leader its group's leader
    with contextlib.suppress(ProcessLookupError):
        os.killpg(pgid, signal.SIGTERM)
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=_TERM_GRACE_S)
    with contextlib.suppress(ProcessLookupError):
        os.killpg(pgid, signal.SIGKILL)
    proc.wait()


def _read(path: Path) -> str:
    try:
        return path.read_text(errors="replace")
    except FileNotFoundError:
        return ""


def _tail(log_path: Path, screen_path: Path, n: int = TAIL_LINES) -> str:
    """Last lines of the log, or of the screen output when the log has nothing."""
    return log_tail(log_path, n) or log_tail(screen_path, n)


def thermo_has_nan(log_text: str) -> bool:
    """True if a thermo table (between ``Step`` header and ``Loop time``) holds NaN or inf."""
    inside = False
    for line in log_text.splitlines():
        if _THERMO_START_RE.match(line):
            inside = True
            continue
        if _THERMO_END_RE.match(line):
            inside = False
            continue
        if inside and _NAN_RE.search(line):
            return True
    return False


def _check(returncode: int, log_path: Path, screen_path: Path, allow_lost: bool) -> None:
    """Raise LiggghtsFailed with the log tail if the run did not succeed."""
    log_text = _read(log_path)
    screen_text = _read(screen_path)
    problems: list[str] = []
    retryable = False
    errors = _ERROR_RE.findall(log_text) or _ERROR_RE.findall(screen_text)
    if errors:
        problems.append(errors[0].strip())
    if returncode < 0:
        # killed by a signal (out of memory, node going down): may well pass next time
        problems.append(f"killed by signal {-returncode}")
        retryable = not errors
    elif returncode != 0:
        problems.append(f"exit code {returncode}")
    if not allow_lost:
        # LIGGGHTS writes warnings to the screen only
        lost = _LOST_RE.findall(log_text) or _LOST_RE.findall(screen_text)
        if lost:
            problems.append(lost[0].strip())
    if thermo_has_nan(log_text):
        problems.append("NaN or inf in thermo output")
    if not log_text and not problems:
        problems.append(f"no log written at {log_path}")
    if problems:
        raise LiggghtsFailed(
            "LIGGGHTS failed: " + "; ".join(dict.fromkeys(problems)),
            log_tail=_tail(log_path, screen_path),
            retryable=retryable,
        )
