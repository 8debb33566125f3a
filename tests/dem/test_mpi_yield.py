"""Ranks that share their CPUs with other work yield them while they wait for a message.

OpenMPI's ranks poll busily unless MPI itself counts the node oversubscribed; other work on
the node (another pytest worker, another Celery run) is not in its count, and polling ranks
beside it ran a 2-rank smoke run 4.9x slower than yielding ones (``python -m
bench.mpi_yield``). ``auto`` yields when the ranks and the processes runnable now outnumber
the CPUs; ``DEMDOE_MPI_YIELD`` forces it either way; OpenMPI's own variable is left alone.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from solver.dem.model.plan import plan_run
from solver.dem.model.spec import RunSpec
from solver.dem.parallel import (
    YIELD_ENV,
    decompose,
    local_slots,
    runnable_elsewhere,
    yield_when_idle,
)
from solver.dem.simulate import simulate
from solver.errors import InputError

SPEC = RunSpec(rotor_speed_rpm=2000, forward_speed_m_s=1.0, clearance_cm=10,
               fidelity="smoke", seed=1, dumps="none", cores=2, simulated_time_s=0.15)
YIELD_FLAGS = ["--mca", "mpi_yield_when_idle", "1"]


def _has_yield(launcher: list[str]) -> bool:
    return any(launcher[i:i + 3] == YIELD_FLAGS for i in range(len(launcher)))


@pytest.fixture
def spinners() -> Iterator[int]:
    """As many spinning processes as this process has CPUs, until the test ends."""
    n = local_slots()
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]
    time.sleep(0.5)  # running, not starting
    yield n
    for p in procs:
        p.kill()
        p.wait()


@pytest.fixture(autouse=True)
def _no_openmpi_override(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("OMPI_MCA_mpi_yield_when_idle", raising=False)
    monkeypatch.delenv(YIELD_ENV, raising=False)
    monkeypatch.delenv("DEMDOE_MPIRUN", raising=False)


def test_auto_yields_when_other_work_holds_the_cpus(spinners: int) -> None:
    # the spinners are runnable whenever the kernel looks (one may be between slices)
    assert runnable_elsewhere() >= spinners - 1
    assert yield_when_idle(2)
    assert _has_yield(decompose(plan_run(SPEC)).launcher())


def test_forced_either_way_and_openmpis_own_variable_left_to_decide(
    monkeypatch: pytest.MonkeyPatch, spinners: int
) -> None:
    ranks = decompose(plan_run(SPEC))
    monkeypatch.setenv(YIELD_ENV, "off")
    assert not yield_when_idle(2) and not _has_yield(ranks.launcher())
    monkeypatch.setenv(YIELD_ENV, "on")
    assert yield_when_idle(1) and _has_yield(ranks.launcher())
    monkeypatch.setenv("OMPI_MCA_mpi_yield_when_idle", "0")
    assert not _has_yield(ranks.launcher())


def test_one_rank_has_no_launcher_to_tell(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(YIELD_ENV, "on")
    assert decompose(plan_run(SPEC.model_copy(update={"cores": 1}))).launcher() == []


def test_an_unknown_value_is_refused_naming_the_variable_before_any_file(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv(YIELD_ENV, "sometimes")
    with pytest.raises(InputError) as err:
        simulate(SPEC, tmp_path / "run")
    assert err.value.field == YIELD_ENV and "sometimes" in err.value.message
    assert not (tmp_path / "run").exists()


@pytest.mark.liggghts
@pytest.mark.timeout(300)
def test_a_two_rank_run_with_yielding_ranks_runs_to_its_end_and_says_so(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv(YIELD_ENV, "on")
    result = simulate(SPEC, tmp_path / "run")
    assert result.status == "completed" and result.responses["bonds_broken"] >= 0
    doc = json.loads((tmp_path / "run" / "result.json").read_text())
    assert doc["parallel"]["ranks"] == 2 and _has_yield(doc["parallel"]["launcher"])
    assert "1 by 2 by 1 MPI processor grid" in (tmp_path / "run" / "log.liggghts").read_text()


@pytest.mark.liggghts
@pytest.mark.timeout(300)
def test_the_benchmark_times_both_policies_and_prints_their_ratio(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    from bench import mpi_yield

    out = tmp_path / "yield.json"
    monkeypatch.setattr(sys, "argv", ["mpi_yield", "--busy", "0", "--repeats", "1",
                                      "--simulated-time", "0.05", "--out", str(out)])
    assert mpi_yield.main() == 0
    rows = json.loads(out.read_text())["rows"]
    assert [(r["busy_processes"], r["policy"]) for r in rows] == [(0, "off"), (0, "on")]
    assert [_has_yield(r["launcher"]) for r in rows] == [False, True]
    assert all(r["median_s"] > 0 for r in rows)
    assert capsys.readouterr().out.splitlines()[-1].split()[0] == "0"
    monkeypatch.setattr(sys, "argv", ["mpi_yield", "--repeats", "0"])
    assert mpi_yield.main() == 2
    # the benchmark put the caller's setting back
    assert YIELD_ENV not in os.environ
