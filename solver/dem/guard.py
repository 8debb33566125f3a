"""A guard between the runner and ``mpirun``: when the run ends, for whatever reason, no rank
outlives it.

Why a process of its own: a parent-death signal reaches only the process it is armed in,
and ``mpirun`` cannot pass one on to the ranks it starts. Killed (``kill -9`` of a worker, a
parent-death SIGKILL), ``mpirun`` leaves its ranks running as orphans of init. The guard is
a *child subreaper* (``PR_SET_CHILD_SUBREAPER``): orphans of anything below it become its
children instead of init's, so it can always find and end them. It ends them when

- it is told to (SIGTERM/SIGINT/SIGHUP: the runner's cancel and timeout, or its own
  parent-death signal when the runner or the worker dies): SIGTERM to every descendant
  (``mpirun`` forwards it), SIGKILL to what is left after a grace;
- the command exits: anything still below it (ranks of an ``mpirun`` that died) is killed.

Run as a script (``python guard.py CMD ...``), standard library only, so it starts fast
and needs no import path. Its exit status is the command's; a command killed by a signal
is reported by the guard dying of the same signal, as if there were no guard.
Linux only (prctl, /proc); elsewhere it still runs the command and kills its children.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import time

PR_SET_PDEATHSIG = 1
PR_SET_CHILD_SUBREAPER = 36
GRACE_S = 1.0
"""Between SIGTERM and SIGKILL; shorter than the runner's own grace (solver/dem/runner.py)."""
_POLL_S = 0.05
_STOP_SIGNALS = (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)


def _prctl(option: int, value: int) -> None:
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(option, value, 0, 0, 0)


def descendants(root: int) -> list[int]:
    """Every process below ``root`` (children first), from /proc's parent links."""
    children: dict[int, list[int]] = {}
    try:
        entries = os.listdir("/proc")
    except OSError:
        return []
    for entry in entries:
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", encoding="ascii", errors="replace") as fh:
                stat = fh.read()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])  # the name may hold spaces and ')'
        children.setdefault(ppid, []).append(int(entry))
    found: list[int] = []
    stack = [root]
    while stack:
        for pid in children.get(stack.pop(), []):
            found.append(pid)
            stack.append(pid)
    return found


def _signal_all(sig: int) -> int:
    pids = descendants(os.getpid())
    for pid in pids:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.kill(pid, sig)
    return len(pids)


def _reap() -> None:
    """Collect every exited child (adopted orphans included), without blocking."""
    while True:
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return


def _end_everything(command: int, status: int | None) -> int | None:
    """SIGTERM all below, SIGKILL what is left after the grace; the command's status."""
    _signal_all(signal.SIGTERM)
    deadline = time.monotonic() + GRACE_S
    while time.monotonic() < deadline:
        if status is None:
            pid, st = os.waitpid(command, os.WNOHANG)
            if pid:
                status = st
        _reap()
        if status is not None and not descendants(os.getpid()):
            return status
        time.sleep(_POLL_S)
    for _ in range(200):  # a bound, in case something keeps forking
        if not _signal_all(signal.SIGKILL):
            break
        time.sleep(_POLL_S)
        if status is None:
            pid, st = os.waitpid(command, os.WNOHANG)
            if pid:
                status = st
        _reap()
    return status


def run(argv: list[str]) -> int:
    """Run ``argv`` under the guard; returns the exit code (or dies of the command's signal)."""
    parent = os.getppid()
    _prctl(PR_SET_CHILD_SUBREAPER, 1)
    _prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    stop: list[int] = []
    for sig in _STOP_SIGNALS:
        signal.signal(sig, lambda signum, _frame: stop.append(signum))
    if os.getppid() != parent:  # the parent died before the death signal was armed
        return 128 + signal.SIGTERM
    try:
        command = os.posix_spawnp(argv[0], argv, os.environ)
    except OSError as err:
        print(f"guard: cannot start {argv[0]}: {err}", file=sys.stderr)
        return 127
    status: int | None = None
    while status is None and not stop:
        pid, st = os.waitpid(command, os.WNOHANG)
        if pid:
            status = st
        else:
            time.sleep(_POLL_S)
    status = _end_everything(command, status)
    if stop and status is None:
        return 128 + stop[0]
    assert status is not None
    if os.WIFSIGNALED(status):
        died_of = os.WTERMSIG(status)
        signal.signal(died_of, signal.SIG_DFL)
        os.kill(os.getpid(), died_of)
    return os.waitstatus_to_exitcode(status) if not stop else 128 + stop[0]


if __name__ == "__main__":
    if len(sys.argv) < 2:
        print("usage: guard.py COMMAND [ARG ...]", file=sys.stderr)
        sys.exit(2)
    sys.exit(run(sys.argv[1:]))
