"""A bonded chopper run on 2 MPI ranks runs to its end, and agrees with the serial run.

Before patch 0005 every such run died at the first ``run`` command after a bond had broken
with its two spheres on different ranks: LIGGGHTS' box-size check (after every ``run``,
with the periodic width) looked the broken bond's partner up and stopped with "Bond atom
missing in box size check". The smoke deck releases straw in batches, one ``run`` each, so
a run that ends has passed that check many times after breaks.

Serial and MPI runs of the same deck differ in the order of force sums (contacts of one
sphere arrive from different ranks), and the chopper is chaotic, so their trajectories
part; what must agree is every response within the scatter over seeds. That scatter was
measured by ``python -m bench.scale`` (4 seeds on one rank, docs/data/
mpi_agreement_smoke.json); a difference of two runs may be 4 seed standard deviations
(2.8 of the difference's own) before it counts as disagreement, and what no seed changes
(straw released, bonds formed) must be equal.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from solver.dem.model.spec import RunSpec
from solver.dem.simulate import simulate

pytestmark = [pytest.mark.liggghts, pytest.mark.timeout(300)]

ROOT = Path(__file__).resolve().parents[2]
SCATTER = ROOT / "docs" / "data" / "mpi_agreement_smoke.json"
SPEC = RunSpec(rotor_speed_rpm=2000, forward_speed_m_s=1.0, clearance_cm=10,
               fidelity="smoke", seed=1, dumps="none")
K_SD = 4.0


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[int, tuple[Path, dict[str, float]]]:
    out = {}
    for cores in (1, 2):
        d = tmp_path_factory.mktemp(f"ranks{cores}")
        result = simulate(SPEC.model_copy(update={"cores": cores}), d)
        assert result.status == "completed"
        out[cores] = (d, result.responses)
    return out


def test_a_bonded_run_on_two_ranks_passes_every_box_check_after_breaks(
    runs: dict[int, tuple[Path, dict[str, float]]]
) -> None:
    run_dir, responses = runs[2]
    log = (run_dir / "log.liggghts").read_text()
    assert "1 by 2 by 1 MPI processor grid" in log
    assert "communicate     single cutoff" in (run_dir / "in.chopper").read_text()
    doc = json.loads((run_dir / "result.json").read_text())
    assert doc["parallel"]["ranks"] == 2 and doc["status"] == "completed"
    assert responses["bonds_broken"] > 0
    # breaks happened before later run commands began: each of those checked the box
    breaks = [int(line.split()[0]) for part in sorted(run_dir.glob("bond_breaks.txt*"))
              for line in part.read_text().splitlines()
              if line.strip() and not line.startswith("#")]
    # each rank writes its own breaks, and post-processing reads them all
    assert len(breaks) == responses["bonds_broken"]
    starts = [int(m) for m in re.findall(r"^\s*Step .*\n\s*(\d+)\s", log, re.MULTILINE)]
    assert breaks and sum(1 for s in starts if s > min(breaks)) >= 3, (min(breaks), starts)
    assert "Bond atom missing" not in log


def test_serial_and_two_ranks_agree_within_seed_scatter(
    runs: dict[int, tuple[Path, dict[str, float]]]
) -> None:
    scatter = json.loads(SCATTER.read_text())["agreement"]
    serial, mpi = runs[1][1], runs[2][1]
    checked = 0
    for row in scatter:
        name = row["response"]
        sd = max(v for k, v in row.items() if k.startswith("sd_") and v is not None)
        if not isinstance(serial.get(name), int | float):
            continue
        # what no seed changes (straw released, bonds formed) must not change with ranks
        allowed = K_SD * sd if sd > 0 else 1e-9 * abs(float(serial[name]))
        assert abs(float(mpi[name]) - float(serial[name])) <= allowed, (
            name, serial[name], mpi[name], sd)
        checked += 1
    assert checked >= 15
