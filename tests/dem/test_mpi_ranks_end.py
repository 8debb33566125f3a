"""Every MPI rank ends with its run: cancelled, timed out, or its worker killed.

OpenMPI puts each rank in a process group of its own, so neither a kill of the runner's
group nor a parent-death signal (which reaches only mpirun) ends the ranks; the guard
(solver/dem/guard.py) does. These tests run the real MPI build on a smoke chopper deck on
2 ranks and look for LIGGGHTS processes in /proc afterwards.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from solver.dem.binary import liggghts_binary
from solver.dem.model.prepare import prepare_run
from solver.dem.model.spec import RunSpec
from solver.dem.parallel import decompose
from solver.dem.runner import RunCancelled, RunTimedOut, run_liggghts
from solver.errors import SimulationError

pytestmark = [pytest.mark.liggghts, pytest.mark.timeout(240)]

ROOT = Path(__file__).resolve().parents[2]
# a long smoke run: it is always stopped before its end
SPEC = RunSpec(rotor_speed_rpm=2000, forward_speed_m_s=1.0, clearance_cm=10,
               fidelity="smoke", cores=2, simulated_time_s=5.0)


def liggghts_pids(directory: Path) -> list[int]:
    """LIGGGHTS processes (ranks) whose working directory is ``directory``."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if (Path(os.readlink(entry / "cwd")) == directory.resolve()
                    and "lmp" in (entry / "comm").read_text()):
                state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
                if state != "Z":
                    found.append(int(entry.name))
        except OSError:
            continue
    return found


def _wait(cond: object, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if callable(cond) and cond():
            return
        time.sleep(0.1)
    pytest.fail(f"timed out waiting for {what}")


@pytest.fixture(scope="module")
def mpi_binary() -> Path:
    try:
        return liggghts_binary("mpi")
    except SimulationError as err:
        pytest.fail(err.one_line())


def _prepared(run_dir: Path) -> tuple[Path, list[str]]:
    prep = prepare_run(SPEC, run_dir)
    ranks = decompose(prep.plan)
    assert ranks.ranks == 2 and "processors      1 2 1" in prep.deck.read_text()
    return prep.deck, ranks.launcher()


def test_cancel_ends_every_rank(mpi_binary: Path, tmp_path: Path) -> None:
    deck, launcher = _prepared(tmp_path)
    cancel = threading.Event()
    seen: list[int] = []

    def watch() -> None:
        _wait(lambda: len(liggghts_pids(tmp_path)) == 2, 60, "both ranks to start")
        seen.extend(liggghts_pids(tmp_path))
        cancel.set()

    watcher = threading.Thread(target=watch)
    watcher.start()
    with pytest.raises(RunCancelled):
        run_liggghts(deck, tmp_path, timeout_s=120, binary=mpi_binary, cancel=cancel,
                     launcher=launcher)
    watcher.join()
    assert len(seen) == 2
    assert liggghts_pids(tmp_path) == []


def test_time_limit_ends_every_rank(mpi_binary: Path, tmp_path: Path) -> None:
    deck, launcher = _prepared(tmp_path)
    with pytest.raises(RunTimedOut):
        run_liggghts(deck, tmp_path, timeout_s=4, binary=mpi_binary, launcher=launcher)
    assert liggghts_pids(tmp_path) == []


WORKER = """
import sys
from pathlib import Path
from solver.dem.model.spec import RunSpec
from solver.dem.simulate import simulate
from worker import procgroup

spec = RunSpec.model_validate_json(sys.argv[2])
procgroup.execute(lambda d: simulate(spec, d).responses, Path(sys.argv[1]),
                  time_limit_s=300, should_stop=lambda: False, poll_s=0.2)
"""


def test_a_killed_worker_leaves_no_rank(mpi_binary: Path, tmp_path: Path) -> None:
    # the worker's own code path: procgroup's forked child runs simulate(), which starts
    # the guard, mpirun and the ranks; then the worker is killed with SIGKILL
    run_dir = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    worker = subprocess.Popen([sys.executable, "-c", WORKER, str(run_dir),
                               SPEC.model_dump_json()], env=env, cwd=ROOT)
    try:
        _wait(lambda: len(liggghts_pids(run_dir)) == 2, 90, "both ranks to start")
        os.kill(worker.pid, signal.SIGKILL)
        worker.wait()
        _wait(lambda: not liggghts_pids(run_dir), 15, "every rank to end")
    finally:
        if worker.poll() is None:
            worker.kill()
        for pid in liggghts_pids(run_dir):  # do not leave ranks on a failing test
            os.kill(pid, signal.SIGKILL)
