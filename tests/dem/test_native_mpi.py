"""Serial and MPI builds of our LIGGGHTS give the same bonded-chain trajectory.

A tumbling chain of 24 bonded spheres crosses the boundary x = 0 between two MPI ranks, so
bonds, their history (shear force, moments) and broken-bond bookkeeping migrate between
processors. Two facts make a strict comparison the right one (docs/liggghts-build.md,
"Serial and MPI runs"):

- the chain is not at a threshold: velocities perturbed by 1e-12 (relative) move the final
  state by less than 1e-9 and change no break event, so a round-off difference between
  serial and MPI cannot flip a bond;
- a chain's sums are order-independent (each sphere has at most two bonds, and a + b == b + a
  in floating point), so the two-rank trajectory equals the serial one, not just to within
  a tolerance; only thermo sums over ranks may differ in their last digits.

A bond whose partner lies on the other rank beyond the ghost cutoff cannot be computed
there. The decks below give a ghost cutoff that covers every intact bond; without one (no
pair style: LIGGGHTS' ghost layer is then only skin/2 + radius = 0.8 mm, less than a 1.1 mm
bond) the MPI build must stop with an error, not break the bond as ``partner_missing``
while the serial run keeps it.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from solver.dem.runner import LiggghtsFailed, run_liggghts
from tests.dem.test_native_bond import (
    DENSITY,
    DT,
    HEADER,
    KN,
    KT,
    RADIUS,
    SPACING,
    thermo_tables,
)

pytestmark = pytest.mark.liggghts

N = 24
STEPS = 6000
STRENGTHS = (5.0e4, 8.0e4, 1.2e5)  # most bonds break / a few / none in this chain
# An intact bond is shorter than r0 + sigma_max/kn (the normal stress alone would break a
# longer one); twice that is the ghost cutoff: every intact bond's partner is a ghost.
GHOST_CUTOFF = 2.0 * (SPACING + max(STRENGTHS) / KN)
# Final per-atom state: serial vs MPI and serial vs perturbed serial, relative to the largest
# value of each quantity. Measured: MPI 0 (bit-identical); 1e-12 perturbation <= ~1e-11.
STATE_RTOL = 1e-9
PERTURBATION = 1e-12
STATE = ("x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz")


def _write_chain(path: Path, perturbation: float = 0.0) -> None:
    """The chain along x across x = 0, spinning and stretching; velocities exact (repr)."""
    lines = [
        "demdoe mpi test",
        "",
        f"{N} atoms",
        "1 atom types",
        f"{N - 1} bonds",
        "1 bond types",
        "",
        "-0.05 0.05 xlo xhi",
        "-0.05 0.05 ylo yhi",
        "-0.05 0.05 zlo zhi",
        "",
        "Atoms",
        "",
    ]
    for i in range(N):
        x = (i - N / 2 + 0.5) * SPACING
        lines.append(f"{i + 1} 1 {x!r} 0.0 0.0 {2 * RADIUS!r} {DENSITY!r} 1")
    lines += ["", "Velocities", ""]
    for i in range(N):
        v0 = (
            2.0 * math.sin(i),
            2.5 * math.cos(2 * i),
            -1.5 * math.sin(3 * i),
            1500 * math.cos(i),
            -1250 * math.sin(2 * i),
            1750 * math.cos(3 * i),
        )
        v = [c * (1.0 + perturbation * math.sin(7 * i + k + 1)) for k, c in enumerate(v0)]
        lines.append(f"{i + 1} " + " ".join(repr(c) for c in v))
    lines += ["", "Bonds", ""]
    lines += [f"{i} 1 {i} {i + 1}" for i in range(1, N)]
    path.write_text("\n".join(lines) + "\n")


def _deck(workdir: Path, processors: str, strength: float, *, ghost_cutoff: bool) -> Path:
    comm = f"communicate single cutoff {GHOST_CUTOFF!r} vel yes" if ghost_cutoff else ""
    deck = workdir / "in.chain"
    deck.write_text(
        HEADER
        + f"""processors {processors}
{comm}
read_data data
bond_style parallel events breaks.txt
bond_coeff 1 {KN} {KT} {strength} {strength} radius {RADIUS}
neighbor 0.0005 bin
fix integr all nve/sphere
timestep {DT}
compute eb all pe bond
compute nb all bond/parallel
thermo_style custom step ke c_eb c_nb[1] c_nb[2] c_nb[3] c_nb[4] c_nb[5]
thermo_modify format float %.15g
thermo 500
run {STEPS}
write_dump all custom final.txt id {" ".join(STATE)} modify sort id format "%d{" %.17g" * 9}"
"""
    )
    return deck


class Run:
    """One run's thermo table, break events (all ranks) and final per-atom state."""

    def __init__(self, workdir: Path) -> None:
        self.thermo = thermo_tables(workdir / "log.liggghts")[-1]
        self.events: list[tuple[int, int, int, str]] = []
        for path in sorted(workdir.glob("breaks.txt*")):  # rank 0, then breaks.txt.<rank>
            for line in path.read_text().splitlines():
                if line and not line.startswith("#"):
                    w = line.split()
                    self.events.append((int(w[0]), int(w[2]), int(w[3]), w[7]))
        self.events.sort()
        rows = [
            [float(w) for w in line.split()]
            for line in (workdir / "final.txt").read_text().splitlines()[9:]
        ]
        assert [int(r[0]) for r in rows] == list(range(1, N + 1))
        self.state = {name: [r[k + 1] for r in rows] for k, name in enumerate(STATE)}


def _run(
    workdir: Path,
    binary: Path,
    strength: float,
    *,
    mpirun: str | None = None,
    perturbation: float = 0.0,
    ghost_cutoff: bool = True,
) -> Run:
    workdir.mkdir()
    _write_chain(workdir / "data", perturbation)
    launcher = (mpirun, "-np", "2", "--allow-run-as-root", "--oversubscribe") if mpirun else ()
    deck = _deck(workdir, "2 1 1" if mpirun else "1 1 1", strength, ghost_cutoff=ghost_cutoff)
    run_liggghts(deck, workdir, timeout_s=120, binary=binary, launcher=launcher)
    return Run(workdir)


def _state_deviation(a: Run, b: Run) -> float:
    """Largest difference of any final per-atom quantity, relative to its largest value."""
    worst = 0.0
    for name in STATE:
        scale = max(abs(v) for v in a.state[name])
        diff = max(abs(p - q) for p, q in zip(a.state[name], b.state[name], strict=True))
        worst = max(worst, diff / scale)
    return worst


@pytest.mark.parametrize("strength", STRENGTHS)
def test_serial_chain_is_not_at_a_threshold(
    binaries: tuple[Path, Path, str], tmp_path: Path, strength: float
) -> None:
    serial, _, _ = binaries
    base = _run(tmp_path / "base", serial, strength)
    nudged = _run(tmp_path / "nudged", serial, strength, perturbation=PERTURBATION)
    assert nudged.events == base.events
    deviation = _state_deviation(base, nudged)
    assert 0.0 < deviation < STATE_RTOL, "the perturbation must reach the run and stay small"
    if strength < max(STRENGTHS):
        assert base.thermo[-1]["nb[2]"] > 0, "the test must break bonds to exercise them"
    assert base.thermo[-1]["nb[1]"] > 0, "and keep some"
    assert base.thermo[-1]["nb[5]"] == 0


@pytest.mark.parametrize("strength", STRENGTHS)
def test_mpi_two_ranks_match_serial(
    binaries: tuple[Path, Path, str], tmp_path: Path, strength: float
) -> None:
    serial, mpi, mpirun = binaries
    a = _run(tmp_path / "serial", serial, strength)
    b = _run(tmp_path / "mpi", mpi, strength, mpirun=mpirun)
    assert b.events == a.events
    assert len(a.thermo) == len(b.thermo) == STEPS // 500 + 1
    for row_a, row_b in zip(a.thermo, b.thermo, strict=True):
        for count in ("nb[1]", "nb[2]", "nb[3]", "nb[4]", "nb[5]"):
            assert row_b[count] == row_a[count]
        # thermo sums over ranks: summation order only
        assert row_b["KinEng"] == pytest.approx(row_a["KinEng"], rel=1e-12)
        assert row_b["eb"] == pytest.approx(row_a["eb"], rel=1e-12, abs=1e-24)
    assert _state_deviation(a, b) < STATE_RTOL


def test_partner_beyond_the_ghost_cutoff_stops_the_mpi_run(
    binaries: tuple[Path, Path, str], tmp_path: Path
) -> None:
    # Without a ghost cutoff the strongest chain's bond 12-13 (its partner 0.8 mm past x = 0
    # while its owner is still on the other rank) cannot be computed on two ranks.
    serial, mpi, mpirun = binaries
    kept = _run(tmp_path / "serial", serial, max(STRENGTHS), ghost_cutoff=False)
    assert kept.events == []
    with pytest.raises(LiggghtsFailed, match="beyond the ghost cutoff"):
        _run(tmp_path / "mpi", mpi, max(STRENGTHS), mpirun=mpirun, ghost_cutoff=False)
