"""solver.dem.runner against the real binary: success, failures with their log tail, kills."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import pytest

from solver.dem.runner import (
    LiggghtsFailed,
    RunCancelled,
    RunTimedOut,
    run_liggghts,
    thermo_has_nan,
)
from solver.errors import SimulationError

TINY = """units si
atom_style granular
atom_modify map array sort 0 0
boundary f f f
region box block -0.01 0.01 -0.01 0.01 -0.01 0.01
create_box 1 box
create_atoms 1 single 0 0 0
set atom 1 diameter 0.001 density 1000
fix integr all nve/sphere
timestep 1e-6
thermo 10
"""


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def _leader_pid(log_dir: Path) -> int:
    return int((log_dir / "pid").read_text().split()[0])


@pytest.mark.liggghts
def test_successful_run_reports_exit_code_wall_time_and_log(binary: Path, tmp_path: Path) -> None:
    deck = tmp_path / "in.ok"
    deck.write_text(TINY + "run 100\n")
    outcome = run_liggghts(deck, tmp_path / "run", timeout_s=30, binary=binary, log_name="log.x")
    assert outcome.exit_code == 0
    assert outcome.log_path == (tmp_path / "run" / "log.x").resolve()
    assert "Loop time" in outcome.log_path.read_text()
    assert 0 < outcome.wall_time_s < 30


@pytest.mark.liggghts
def test_failing_deck_raises_with_its_log_tail(binary: Path, tmp_path: Path) -> None:
    deck = tmp_path / "in.bad"
    deck.write_text(TINY + "run 10\nfix nonsense all no_such_fix_style\nrun 10\n")
    with pytest.raises(LiggghtsFailed) as caught:
        run_liggghts(deck, tmp_path, timeout_s=30, binary=binary)
    err = caught.value
    assert "ERROR" in err.message and "no_such_fix_style" in err.log_tail
    assert err.retryable is False  # the deck is wrong: running it again cannot help
    assert 0 < len(err.log_tail.splitlines()) <= 50


@pytest.mark.liggghts
def test_lost_atoms_warning_is_a_failure_unless_allowed(binary: Path, tmp_path: Path) -> None:
    deck = tmp_path / "in.lost"
    deck.write_text(TINY + "velocity all set 100 0 0\nthermo_modify lost warn\nrun 200\n")
    with pytest.raises(LiggghtsFailed, match="Lost atoms"):
        run_liggghts(deck, tmp_path / "strict", timeout_s=30, binary=binary)
    outcome = run_liggghts(
        deck, tmp_path / "open", timeout_s=30, binary=binary, allow_lost_atoms=True
    )
    assert outcome.exit_code == 0


@pytest.mark.liggghts
@pytest.mark.parametrize("how", ["timeout", "cancel"])
def test_timeout_and_cancel_kill_the_process_group(binary: Path, tmp_path: Path, how: str) -> None:
    # A shell launcher records the leader's pid, then execs LIGGGHTS in the same group.
    deck = tmp_path / "in.long"
    deck.write_text(TINY + "thermo 100000\nrun 2000000000\n")
    launcher = ["sh", "-c", f'echo $$ > {tmp_path}/pid; exec "$@"', "sh"]
    cancel = threading.Event()
    if how == "cancel":
        threading.Timer(0.5, cancel.set).start()
    expected: type[SimulationError] = RunTimedOut if how == "timeout" else RunCancelled
    with pytest.raises(expected):
        run_liggghts(
            deck,
            tmp_path,
            timeout_s=1.0 if how == "timeout" else 60.0,
            binary=binary,
            cancel=cancel,
            launcher=launcher,
        )
    assert not _pid_alive(_leader_pid(tmp_path))


def test_missing_deck_is_an_input_problem(tmp_path: Path) -> None:
    with pytest.raises(SimulationError) as caught:
        run_liggghts(tmp_path / "nope", tmp_path, timeout_s=5, binary=Path("/bin/true"))
    assert caught.value.field == "deck" and caught.value.retryable is False


def test_nan_in_thermo_table_is_detected_but_not_elsewhere() -> None:
    clean = "Step Temp E_pair\n 0 1.5 -2\n 10 1.4 -2.1\nLoop time of 0.1\nvariable nan_ok\n"
    assert not thermo_has_nan(clean)
    assert thermo_has_nan("Step Temp\n 0 1.5\n 10 -nan\nLoop time of 0.1\n")
    assert thermo_has_nan("Step Temp\n 0 inf\n")
    assert not thermo_has_nan("Step Temp\n 0 1.5\nLoop time of 0.1\n 10 nan\n")
