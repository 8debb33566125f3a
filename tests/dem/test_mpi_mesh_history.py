"""A contact's history survives an atom moved to another rank between two ``run``s.

LIGGGHTS keeps a sphere's contacts with a mesh wall in slots
(``FixContactHistoryMesh``). When the sphere slides from one triangle onto the next, the new
contact takes a free slot and the old one's slot is emptied at the end of the step, so the
filled slots are not the first ones until the next ``pre_exchange`` sorts them.
``Comm::exchange`` always runs right after that sort; ``Irregular::migrate_atoms`` does not
(``displace_atoms`` after a run, as the chopper deck does at every straw release). The
stock code packed the first ``npartner`` slots, so a sphere migrated there arrived with an
empty slot counted as a contact, lost the contact behind it, and the next run stopped with
LIGGGHTS' ``internal error (fix_contact_history_mesh.cpp:479)``. That is what stopped seed 4
of the smoke chopper on 2 ranks (docs/cluster.md); patch 0007 packs the filled slots.

The deck below makes that state on purpose: spheres held on a tessellated floor by
``fix move`` slide across y = 0, the boundary of two ranks, and onto the next row of
triangles within one ``run``, with a skin large enough that nothing re-neighbours on the
way. ``displace_atoms ... move 0 0 0`` then migrates them and a short run follows. On one
rank nothing migrates; on two, the forces (tangential history included) must be the same.

A pair contact (sphere against sphere) keeps its history in the neighbour list between two
``pre_exchange`` calls, which ``migrate_atoms`` neither sends nor keeps in step with the atoms
it renumbers: two touching spheres that changed rank at a ``displace_atoms`` started their
friction again from zero (9.88e-3 N serial, -1.33e-4 N on 2 ranks). Patch 0008 stores it first,
as ``delete_atoms`` does; the second deck slides two touching spheres past each other in z
while both cross y = 0, then displaces them twice (the second call must keep what the first
stored).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from solver.dem.runner import run_liggghts

pytestmark = pytest.mark.liggghts

RADIUS = 0.002
OVERLAP = 1.0e-4
ROW = 0.01  # the floor's rows of two triangles each, along y
SPHERES_X = (-0.03, -0.01, 0.0, 0.01, 0.03)  # one or two triangle changes on the way
START_Y = -0.003
SPEED = 1.0  # m/s along +y
DT = 1.0e-5
SLIDE_STEPS = 700  # 7 mm: every sphere ends past y = 0, on the other rank's side
SKIN = 0.04  # re-neighbour only after 20 mm: no exchange on the way
FORCE = ("fx", "fy", "fz")


def _floor_stl(path: Path, half: float = 0.05) -> None:
    """z = 0, x and y in [-half, half]: rows of ROW along y, each cut by its diagonal."""
    facets = []
    rows = round(2 * half / ROW)
    for k in range(rows):
        y0, y1 = -half + k * ROW, -half + (k + 1) * ROW
        a, b, c, d = (-half, y0), (half, y0), (half, y1), (-half, y1)
        facets += [(a, b, c), (a, c, d)]
    lines = ["solid floor"]
    for tri in facets:
        lines += ["  facet normal 0 0 1", "    outer loop"]
        lines += [f"      vertex {x!r} {y!r} 0.0" for x, y in tri]
        lines += ["    endloop", "  endfacet"]
    lines.append("endsolid floor")
    path.write_text("\n".join(lines) + "\n")


def _data(path: Path, centres: list[tuple[float, float]]) -> None:
    """One sphere of type 1 at each (x, z), all at y = START_Y."""
    atoms = [f"{i + 1} 1 {2 * RADIUS!r} 1000.0 {x!r} {START_Y!r} {z!r}"
             for i, (x, z) in enumerate(centres)]
    path.write_text("\n".join([
        "demdoe mesh history test", "", f"{len(atoms)} atoms", "2 atom types", "",
        "-0.05 0.05 xlo xhi", "-0.05 0.05 ylo yhi", "-0.01 0.03 zlo zhi", "",
        "Atoms", "", *atoms, ""]))


FLOOR = f"""fix floor all mesh/surface file floor.stl type 2
fix walls all wall/gran model hertz tangential history mesh n_meshes 1 meshes floor
fix slide all move linear 0.0 {SPEED!r} 0.0"""
"""The mesh deck: every sphere slides on the floor of triangles along +y."""

PAIR_SLIP = 0.1  # m/s along z of the second sphere against the first: 0.7 mm in the slide
PAIR = f"""group first id 1
group second id 2
fix slide_first first move linear 0.0 {SPEED!r} 0.0
fix slide_second second move linear 0.0 {SPEED!r} {PAIR_SLIP!r}"""
"""The pair deck: two touching spheres slide along +y, the second past the first in z."""


def _deck(workdir: Path, processors: str, motion: str, displacements: int) -> Path:
    deck = workdir / "in.slide"
    displace = "displace_atoms all move 0 0 0 units box\n" * displacements
    deck.write_text(f"""units si
atom_style granular
atom_modify map array sort 0 0
boundary f f f
newton off
processors {processors}
communicate single vel yes
read_data data
neighbor {SKIN} bin
neigh_modify delay 0
fix m_e all property/global youngsModulus peratomtype 5.0e6 5.0e6
fix m_nu all property/global poissonsRatio peratomtype 0.3 0.3
fix m_cor all property/global coefficientRestitution peratomtypepair 2 0.5 0.5 0.5 0.5
fix m_mu all property/global coefficientFriction peratomtypepair 2 0.5 0.5 0.5 0.5
pair_style gran model hertz tangential history
pair_coeff * *
{motion}
timestep {DT!r}
thermo_style custom step atoms
thermo 100
run {SLIDE_STEPS}
{displace}run 1
write_dump all custom forces.txt id x y {" ".join(FORCE)} modify sort id format "%d{" %.17g" * 5}"
""")
    return deck


def _run(workdir: Path, binary: Path, mpirun: str | None = None, *, pair: bool = False,
         ) -> dict[int, list[float]]:
    """Run the mesh deck (or the pair deck) on one rank, or on two with ``mpirun``; each
    sphere's id -> x, y and force."""
    workdir.mkdir()
    if pair:
        touching = 2 * RADIUS - OVERLAP
        _data(workdir / "data", [(0.0, 0.01), (touching, 0.01)])
        motion, displacements = PAIR, 2
    else:
        _floor_stl(workdir / "floor.stl")
        _data(workdir / "data", [(x, RADIUS - OVERLAP) for x in SPHERES_X])
        motion, displacements = FLOOR, 1
    launcher = (mpirun, "-np", "2", "--allow-run-as-root", "--oversubscribe") if mpirun else ()
    deck = _deck(workdir, "1 2 1" if mpirun else "1 1 1", motion, displacements)
    run_liggghts(deck, workdir, timeout_s=120, binary=binary, launcher=launcher)
    rows = [line.split() for line in (workdir / "forces.txt").read_text().splitlines()[9:]]
    return {int(r[0]): [float(v) for v in r[1:]] for r in rows}


def test_slid_spheres_keep_their_mesh_contacts_when_moved_to_the_other_rank(
    binaries: tuple[Path, Path, str], tmp_path: Path
) -> None:
    serial, mpi, mpirun = binaries
    one = _run(tmp_path / "serial", serial)
    two = _run(tmp_path / "mpi", mpi, mpirun)
    assert sorted(one) == sorted(two) == list(range(1, len(SPHERES_X) + 1))
    for sphere, (x, y, fx, fy, fz) in one.items():
        assert y > 0.0, "every sphere must end on the second rank's side"
        assert fz > 0.0, "and still press on the floor"
        assert abs(fy) > 0.0, "with friction from its contact's tangential history"
        assert two[sphere][:2] == [x, y]
        assert two[sphere][2:] == pytest.approx([fx, fy, fz], rel=1e-12)
    mpi_log = (tmp_path / "mpi" / "log.liggghts").read_text()
    assert "1 by 2 by 1 MPI processor grid" in mpi_log
    # the slide re-neighboured nowhere: only displace_atoms moved the spheres between ranks
    assert mpi_log.count("Neighbor list builds = 0") == 2


def test_touching_spheres_keep_their_friction_when_moved_to_the_other_rank(
    binaries: tuple[Path, Path, str], tmp_path: Path
) -> None:
    serial, mpi, mpirun = binaries
    one = _run(tmp_path / "serial", serial, pair=True)
    two = _run(tmp_path / "mpi", mpi, mpirun, pair=True)
    assert sorted(one) == sorted(two) == [1, 2]
    for sphere, (x, y, fx, fy, fz) in one.items():
        assert y > 0.0, "both spheres must end on the second rank's side"
        assert abs(fx) > 0.0, "and still press on each other"
        # the slip along z builds a friction force from the contact's history (0.29 of the
        # normal force); after a reset, one step's slip gives 0.035 of it (without patch 0008
        # on 2 ranks: fz 9.24e-4 N against 8.09e-3 N, docs/cluster.md)
        assert abs(fz) > 0.1 * abs(fx), (sphere, fx, fz)
        assert two[sphere][:2] == [x, y]
        assert two[sphere][2:] == pytest.approx([fx, fy, fz], rel=1e-12)
    assert one[1][4] == pytest.approx(-one[2][4]), "equal and opposite"
    mpi_log = (tmp_path / "mpi" / "log.liggghts").read_text()
    assert "1 by 2 by 1 MPI processor grid" in mpi_log
    assert mpi_log.count("Neighbor list builds = 0") == 2
