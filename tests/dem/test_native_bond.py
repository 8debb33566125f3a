"""bond_style parallel in our LIGGGHTS build, checked against hand-derived mechanics.

Each deck is a handful of spheres, so every test runs in well under a second of LIGGGHTS.
Parameters are the reference study's (examples/reference_dem_parameters.csv) unless a test
needs a bond that cannot break.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from solver.dem.runner import run_liggghts

pytestmark = pytest.mark.liggghts

RADIUS = 0.55e-3  # sphere geometric radius, m
SPACING = 2 * RADIUS  # touching neighbours
DENSITY = 240.0  # kg/m^3
KN = 7.6e8  # N/m^3
KT = 6.8e8  # N/m^3
SIGMA_MAX = 7.7e6  # Pa
TAU_MAX = 7.2e6  # Pa
DT = 2e-6  # s

HEADER = """units si
atom_style hybrid granular bond
atom_modify map array sort 0 0
boundary f f f
newton on
communicate single vel yes
"""


def write_data(
    path: Path,
    positions: list[tuple[float, float, float]],
    bonds: list[tuple[int, int]],
    *,
    half_box: float,
    molecules: list[int] | None = None,
    velocities: list[tuple[float, ...]] | None = None,
) -> None:
    """A data file for atom_style hybrid granular bond (id type x y z diameter density mol)."""
    mols = molecules or [1] * len(positions)
    lines = [
        "demdoe test",
        "",
        f"{len(positions)} atoms",
        "1 atom types",
        f"{len(bonds)} bonds",
        "1 bond types",
        "",
        f"{-half_box} {half_box} xlo xhi",
        f"{-half_box} {half_box} ylo yhi",
        f"{-half_box} {half_box} zlo zhi",
        "",
        "Atoms",
        "",
    ]
    for i, (x, y, z) in enumerate(positions, start=1):
        lines.append(f"{i} 1 {x:.12g} {y:.12g} {z:.12g} {2 * RADIUS} {DENSITY} {mols[i - 1]}")
    if velocities:
        lines += ["", "Velocities", ""]
        lines += [f"{i} " + " ".join(f"{c:.12g}" for c in v) for i, v in enumerate(velocities, 1)]
    lines += ["", "Bonds", ""]
    lines += [f"{n} 1 {a} {b}" for n, (a, b) in enumerate(bonds, start=1)]
    path.write_text("\n".join(lines) + "\n")


def thermo_tables(log: Path) -> list[list[dict[str, float]]]:
    """Each run's thermo table as rows of {column: value}."""
    tables: list[list[dict[str, float]]] = []
    columns: list[str] | None = None
    for line in log.read_text().splitlines():
        words = line.split()
        if words[:1] == ["Step"]:
            columns = words
            tables.append([])
        elif columns and line.startswith("Loop time"):
            columns = None
        elif columns and len(words) == len(columns):
            try:
                tables[-1].append(dict(zip(columns, map(float, words), strict=True)))
            except ValueError:
                continue
    return tables


def events(path: Path) -> list[dict[str, str]]:
    keys = ["step", "time", "tag1", "tag2", "x", "y", "z", "mode", "sigma", "tau"]
    rows = [line.split() for line in path.read_text().splitlines() if not line.startswith("#")]
    return [dict(zip(keys, row, strict=True)) for row in rows]


def bond_area(rb: float = RADIUS) -> float:
    return math.pi * rb**2


def test_bond_under_tension_breaks_at_sigma_max_times_area(binary: Path, tmp_path: Path) -> None:
    # Atom 1 clamped, atom 2 pulled by a force ramped slowly against the bond's axial period
    # (sqrt(m / kn A) ~ 15 us << ramp of 10 ms), so applied force = bond force until it breaks.
    write_data(tmp_path / "data", [(0, 0, 0), (SPACING, 0, 0)], [(1, 2)], half_box=0.1)
    rate = 1000.0  # N/s
    deck = tmp_path / "in.tension"
    deck.write_text(
        HEADER
        + f"""read_data data
neighbor 0.0005 bin
bond_style parallel events breaks.txt
bond_coeff 1 {KN} {KT} {SIGMA_MAX} {TAU_MAX} radius {RADIUS} damp 0.7
group clamp id 1
group pulled id 2
fix frz clamp freeze
variable F equal {rate}*time
fix pull pulled addforce v_F 0.0 0.0
fix integr all nve/sphere
compute nb all bond/parallel
timestep {DT}
thermo_style custom step time v_F f_frz[1] c_nb[1] c_nb[2] c_nb[3]
thermo 10
run 5000
"""
    )
    run_liggghts(deck, tmp_path, timeout_s=60, binary=binary)
    predicted = SIGMA_MAX * bond_area()
    (event,) = events(tmp_path / "breaks.txt")
    assert event["mode"] == "normal"
    applied_at_break = rate * float(event["time"])
    assert applied_at_break == pytest.approx(predicted, rel=0.02)
    rows = thermo_tables(tmp_path / "log.liggghts")[0]
    carried = max(abs(r["frz[1]"]) for r in rows)  # force the clamp had to hold
    assert carried == pytest.approx(predicted, rel=0.02)
    assert rows[-1]["nb[1]"] == 0 and rows[-1]["nb[2]"] == 1 and rows[-1]["nb[3]"] == 1


def test_broken_bond_stays_broken(binary: Path, tmp_path: Path) -> None:
    # Break the bond, then send atom 2 back through its old bond length: no force may act.
    # The pull stops with the break and viscous drag stops atom 2 (the released bond energy
    # would throw it out of the box); the drag is switched off before the way back.
    write_data(tmp_path / "data", [(0, 0, 0), (SPACING, 0, 0)], [(1, 2)], half_box=0.1)
    deck = tmp_path / "in.rebreak"
    deck.write_text(
        HEADER
        + f"""read_data data
neighbor 0.0005 bin
bond_style parallel
bond_coeff 1 {KN} {KT} {SIGMA_MAX} {TAU_MAX} radius {RADIUS}
group clamp id 1
group pulled id 2
fix frz clamp freeze
compute nb all bond/parallel
variable F equal 1000.0*time*c_nb[1]
fix pull pulled addforce v_F 0.0 0.0
fix drag pulled viscous 0.01
fix integr all nve/sphere
variable x2 equal x[2]
variable vx2 equal vx[2]
timestep {DT}
thermo_style custom step f_frz[1] v_x2 v_vx2 c_nb[1] c_nb[2]
thermo 100
run 5000
unfix pull
unfix drag
velocity pulled set -1.0 0.0 0.0
run 15000
"""
    )
    run_liggghts(deck, tmp_path, timeout_s=60, binary=binary)
    first, second = thermo_tables(tmp_path / "log.liggghts")
    assert first[-1]["nb[2]"] == 1
    assert min(r["x2"] for r in second) < 0.0  # it did pass back through the old bond
    for row in second:
        assert row["frz[1]"] == 0.0
        assert row["vx2"] == -1.0
        assert row["nb[1]"] == 0 and row["nb[2]"] == 1


@pytest.mark.parametrize(("kink_m", "residual"), [(5.0e-5, 1.0), (2.0e-5, 0.5)],
                         ids=["plateau", "softening"])
def test_kinked_bond_holds_its_kink_moment_then_tears(binary: Path, tmp_path: Path,
                                                      kink_m: float, residual: float) -> None:
    # Neither sphere is integrated: they keep their places and atom 2 its spin w about y, so
    # the relative rotation phi = w t grows steadily. Elastically the bending moment is
    # kn J/2 phi; with `kink M THETA` it stops at M once phi reaches M / (kn J/2), and the
    # rotation beyond that is the elastic part's plus the hinge's, theta. With
    # `kink_residual RHO` the cap falls linearly, M (1 - s theta) with s = (1 - RHO) / THETA,
    # so with phi = M_b / (kn J/2) + theta the moment is M (1 - s phi) / (1 - M s / (kn J/2)),
    # and the bond tears (mode kink) when theta reaches THETA, at phi = THETA + RHO M /
    # (kn J/2). The bond's energy tells the moment: 0.5 Mb^2 / (kn J/2) plus the shear
    # spring's 0.5 kt A (cj w t)^2 (atom 2's contact point, cj = L/2 from its centre, moves
    # with its spin).
    write_data(tmp_path / "data", [(0, 0, 0), (SPACING, 0, 0)], [(1, 2)], half_box=0.1,
               velocities=[(0, 0, 0, 0, 0, 0), (0, 0, 0, 0, 100.0, 0)])
    w, kink_rot = 100.0, 0.5
    bend = KN * math.pi * RADIUS**4 / 4  # kn J/2, N m/rad
    soften = (1.0 - residual) / kink_rot
    assert kink_m * soften / bend < 1.0  # no snap-back: the softening branch is stable
    shear = KT * bond_area()
    extra = "" if residual == 1.0 else f" kink_residual {residual}"
    deck = tmp_path / "in.kink"
    deck.write_text(
        HEADER
        + f"""read_data data
neighbor 0.0005 bin
bond_style parallel events breaks.txt
bond_coeff 1 {KN} {KT} {SIGMA_MAX} {TAU_MAX} radius {RADIUS} kink {kink_m} {kink_rot}{extra}
compute nb all bond/parallel
compute eb all pe bond
timestep {DT}
thermo_style custom step time c_eb c_nb[1] c_nb[2] c_nb[6] c_nb[7]
thermo_modify format float %.15g
thermo 250
run 8000
"""
    )
    run_liggghts(deck, tmp_path, timeout_s=60, binary=binary)
    (event,) = events(tmp_path / "breaks.txt")
    assert event["mode"] == "kink"
    t_kink = kink_m / bend / w
    t_tear = (kink_rot + residual * kink_m / bend) / w
    assert float(event["time"]) == pytest.approx(t_tear, abs=1.5 * DT)
    rows = thermo_tables(tmp_path / "log.liggghts")[0]
    for r in rows:
        t = r["Step"] * DT
        if r["nb[1]"] == 0:  # torn
            assert r["nb[2]"] == 1 and r["nb[6]"] == 1 and r["eb"] == 0.0
            continue
        phi = w * t
        moment = bend * phi if t <= t_kink else \
            kink_m * (1.0 - soften * phi) / (1.0 - kink_m * soften / bend)
        expected = 0.5 * moment**2 / bend + 0.5 * shear * (SPACING / 2 * w * t) ** 2
        assert r["eb"] == pytest.approx(expected, rel=1e-6, abs=1e-15), t
        assert r["nb[7]"] == (1 if t > t_kink + DT else 0) or abs(t - t_kink) <= DT
    assert rows[-1]["nb[1]"] == 0
    assert any(r["nb[7]"] == 1 for r in rows)  # it was kinked, and intact, for a while
    if residual < 1.0:  # and it did soften: the last intact row carries well below M
        last = [r for r in rows if r["nb[1]"] == 1][-1]
        held = math.sqrt(2 * bend * (last["eb"] - 0.5 * shear * (SPACING / 2 * w *
                                                                   last["Step"] * DT) ** 2))
        assert held < (1.0 + residual) / 2 * kink_m


def test_snapping_kink_tears_where_it_kinks(binary: Path, tmp_path: Path) -> None:
    # A cap that falls faster with the hinge's rotation than the bond unloads (M s > kn J/2)
    # has no equilibrium on its softening branch: the hinge folds at once and tears at the
    # step the moment reaches M.
    write_data(tmp_path / "data", [(0, 0, 0), (SPACING, 0, 0)], [(1, 2)], half_box=0.1,
               velocities=[(0, 0, 0, 0, 0, 0), (0, 0, 0, 0, 100.0, 0)])
    kink_m, kink_rot, residual, w = 5.0e-5, 0.05, 0.0, 100.0
    bend = KN * math.pi * RADIUS**4 / 4
    assert kink_m * (1.0 - residual) / kink_rot > bend
    kink = f"kink {kink_m} {kink_rot} kink_residual {residual}"
    deck = tmp_path / "in.snap"
    deck.write_text(
        HEADER
        + f"""read_data data
neighbor 0.0005 bin
bond_style parallel events breaks.txt
bond_coeff 1 {KN} {KT} {SIGMA_MAX} {TAU_MAX} radius {RADIUS} {kink}
timestep {DT}
run 8000
"""
    )
    run_liggghts(deck, tmp_path, timeout_s=60, binary=binary)
    (event,) = events(tmp_path / "breaks.txt")
    assert event["mode"] == "kink"
    assert float(event["time"]) == pytest.approx(kink_m / bend / w, abs=1.5 * DT)


def test_cantilever_deflection_matches_beam_theory(binary: Path, tmp_path: Path) -> None:
    # A 10-bond chain clamped at one end, a small tip load; the bonds' bending stiffness is
    # kn * (J/2) per unit relative rotation, i.e. EI = kn * L_b * pi R^4 / 4 for the chain.
    n_bonds = 10
    length = n_bonds * SPACING
    ei = KN * SPACING * math.pi * RADIUS**4 / 4
    load = 3 * ei * (0.01 * length) / length**3  # tip deflection 1 % of the length
    write_data(
        tmp_path / "data",
        [(i * SPACING, 0, 0) for i in range(n_bonds + 1)],
        [(i, i + 1) for i in range(1, n_bonds + 1)],
        half_box=0.05,
    )
    # Mass-proportional damping near critical for the first mode (omega_1 = 3.516
    # sqrt(EI / (mu L^4))) so that the chain settles to its static shape quickly.
    mu = DENSITY * 4 / 3 * math.pi * RADIUS**3 / SPACING
    omega1 = 3.516 * math.sqrt(ei / (mu * length**4))
    gamma = 2 * 0.7 * omega1 * mu * SPACING
    deck = tmp_path / "in.cantilever"
    deck.write_text(
        HEADER
        + f"""read_data data
neighbor 0.0005 bin
bond_style parallel
bond_coeff 1 {KN} {KT} 1e15 1e15 radius {RADIUS} damp 0.5
group clamp id 1
group tip id {n_bonds + 1}
fix frz clamp freeze
fix load tip addforce 0.0 {load:.12g} 0.0
fix visc all viscous {gamma:.12g}
fix integr all nve/sphere
variable ytip equal y[{n_bonds + 1}]
variable ztip equal z[{n_bonds + 1}]
timestep {DT}
thermo_style custom step v_ytip v_ztip
thermo_modify format float %.12g
thermo 1000
run 40000
"""
    )
    run_liggghts(deck, tmp_path, timeout_s=60, binary=binary)
    rows = thermo_tables(tmp_path / "log.liggghts")[0]
    deflection = rows[-1]["ytip"]
    settled = rows[-5]["ytip"]
    assert deflection == pytest.approx(settled, rel=1e-4)  # static, not mid-swing
    assert deflection == pytest.approx(load * length**3 / (3 * ei), rel=0.02)
    assert abs(rows[-1]["ztip"]) < 1e-6 * deflection


def test_partner_leaving_the_domain_breaks_the_bond(binary: Path, tmp_path: Path) -> None:
    # Pair 1-2: atom 2 flies out through a fixed wall (lost). Pair 3-4: atom 4, the highest
    # tag, is deleted. Both bonds must break with mode partner_missing, the run must go on.
    write_data(
        tmp_path / "data",
        [(0, 0, 0), (SPACING, 0, 0), (0, 0.005, 0), (SPACING, 0.005, 0)],
        [(1, 2), (3, 4)],
        half_box=0.01,
        molecules=[1, 1, 2, 2],
        velocities=[(0,) * 6, (50, 0, 0, 0, 0, 0), (0,) * 6, (0,) * 6],
    )
    deck = tmp_path / "in.leave"
    deck.write_text(
        HEADER
        + """read_data data
neighbor 0.0005 bin
bond_style parallel events breaks.txt
bond_coeff 1 1.0 1.0 1e20 1e20 radius 0.55e-3
fix integr all nve/sphere
compute nb all bond/parallel
timestep 2e-6
variable n equal atoms
thermo_style custom step v_n c_nb[1] c_nb[2] c_nb[5]
thermo_modify lost ignore
thermo 50
run 200
group gone id 4
delete_atoms group gone
run 100
"""
    )
    outcome = run_liggghts(deck, tmp_path, timeout_s=60, binary=binary)
    assert outcome.exit_code == 0
    first, second = thermo_tables(outcome.log_path)
    assert first[-1]["n"] == 3 and first[-1]["nb[5]"] == 1 and first[-1]["nb[1]"] == 1
    assert second[-1]["n"] == 2 and second[-1]["nb[5]"] == 2 and second[-1]["nb[1]"] == 0
    found = events(tmp_path / "breaks.txt")
    assert [(e["tag1"], e["tag2"], e["mode"]) for e in found] == [
        ("1", "2", "partner_missing"),
        ("3", "4", "partner_missing"),
    ]


def _moving_chain(tmp_path: Path, n: int = 6) -> None:
    """A free chain with arbitrary initial velocities and spins: it bends and twists."""
    write_data(
        tmp_path / "data",
        [(i * SPACING, 0, 0) for i in range(n)],
        [(i, i + 1) for i in range(1, n)],
        half_box=0.05,
        velocities=[
            (
                *(0.03 * math.sin(i), 0.04 * math.cos(2 * i), -0.02 * math.sin(3 * i)),
                *(80 * math.cos(i), -60 * math.sin(2 * i), 90 * math.cos(3 * i)),
            )
            for i in range(n)
        ],
    )


SETTINGS = f"""communicate single vel yes
neighbor 0.0005 bin
fix integr all nve/sphere
timestep {DT}
compute eb all pe bond
compute er all erotate/sphere
compute nb all bond/parallel
thermo_style custom step ke c_er c_eb c_nb[1]
thermo_modify format float %.15g
thermo 250
"""
DUMP = (
    "write_dump all custom {name} id x y z vx vy vz omegax omegay omegaz modify sort id "
    'format "%d %.15g %.15g %.15g %.15g %.15g %.15g %.15g %.15g %.15g"\n'
)


def test_restart_round_trip_continues_identically(binary: Path, tmp_path: Path) -> None:
    _moving_chain(tmp_path)
    first = tmp_path / "in.first"
    first.write_text(
        HEADER
        + f"""read_data data
bond_style parallel
bond_coeff 1 {KN} {KT} 1e15 1e15 radius {RADIUS}
{SETTINGS}run 2000
write_restart chain.restart
run 2000
"""
        + DUMP.format(name="straight.dump")
    )
    second = tmp_path / "in.second"
    second.write_text(
        "atom_modify map array sort 0 0\nread_restart chain.restart\n"
        + SETTINGS
        + "run 2000\n"
        + DUMP.format(name="restarted.dump")
    )
    run_liggghts(first, tmp_path, timeout_s=60, binary=binary, log_name="log.first")
    run_liggghts(second, tmp_path, timeout_s=60, binary=binary, log_name="log.second")
    straight = thermo_tables(tmp_path / "log.first")
    restarted = thermo_tables(tmp_path / "log.second")[0]
    # the bond loads at the restart are mostly accumulated shear and moments: history
    assert straight[1][0]["eb"] > 0
    assert restarted[0]["eb"] == pytest.approx(straight[0][-1]["eb"], rel=1e-12)
    a = (tmp_path / "straight.dump").read_text().splitlines()[9:]
    b = (tmp_path / "restarted.dump").read_text().splitlines()[9:]
    assert len(a) == len(b) == 6
    for row_a, row_b in zip(a, b, strict=True):
        for va, vb in zip(row_a.split(), row_b.split(), strict=True):
            assert float(vb) == pytest.approx(float(va), rel=1e-9, abs=1e-15)


def test_undamped_bonds_conserve_energy(binary: Path, tmp_path: Path) -> None:
    # Forces and torques that are not the exact counterparts of each other (a wrong lever
    # arm, a sign) show up as energy drift of a free, undamped, tumbling chain.
    _moving_chain(tmp_path)
    deck = tmp_path / "in.energy"
    deck.write_text(
        HEADER
        + f"""read_data data
bond_style parallel
bond_coeff 1 {KN} {KT} 1e15 1e15 radius {RADIUS}
{SETTINGS}run 10000
"""
    )
    run_liggghts(deck, tmp_path, timeout_s=60, binary=binary)
    rows = thermo_tables(tmp_path / "log.liggghts")[0]
    totals = [r["KinEng"] + r["er"] + r["eb"] for r in rows]
    assert max(r["eb"] for r in rows) > 0.1 * totals[0]  # the bonds do take up energy
    assert max(totals) - min(totals) < 0.01 * totals[0]


def _tumbling_chains(tmp_path: Path, chains: int = 8, n: int = 12, *,
                     reversed_bonds: bool = False) -> None:
    """Free chains with arbitrary velocities and spins, one of them spinning so fast that
    its axis turns by more than 1e-3 rad per step (the block kernel's exact fallbacks).
    Bonds are held by the lower atom of each pair (atoms a..a+4 in turn: the block kernel's
    chain loads), or with `reversed_bonds` by the higher one (its gathered loads)."""
    positions, bonds, mols, vel = [], [], [], []
    for c in range(chains):
        spin = 700.0 if c == chains - 1 else 90.0
        for i in range(n):
            positions.append((i * SPACING, c * 4e-3, 0.5e-3 * math.sin(c)))
            mols.append(c + 1)
            k = c * n + i
            vel.append((0.05 * math.sin(k), 0.04 * math.cos(2 * k), -0.03 * math.sin(3 * k),
                        spin * math.cos(k), -spin * math.sin(2 * k), spin * math.cos(5 * k)))
            if i:
                pair = (len(positions) - 1, len(positions))
                bonds.append(pair[::-1] if reversed_bonds else pair)
    write_data(tmp_path / "data", positions, bonds, half_box=0.06, molecules=mols,
               velocities=vel)


@pytest.mark.parametrize("order", ["chain", "gathered"])
@pytest.mark.parametrize("kink", ["", "kink 1e-10 0.02", "kink 1e-10 0.02 kink_residual 0.5"],
                         ids=["elastic", "kinking", "softening"])
def test_four_bond_blocks_equal_the_scalar_loop_bit_for_bit(
    binary: Path, tmp_path: Path, kink: str, order: str
) -> None:
    """The default kernel computes bonds four at a time; `kernel scalar` one at a time, and
    `kernel baseline` one at a time in the loop built for a CPU without x86-64-v3 (libm's
    fma in place of the FMA instruction). With bonds that bend, twist, break (and kink)
    during the run, all give the same positions, velocities and spins to the last bit, and
    the same break events: with the atoms of each block's bonds in chain order (loaded as
    whole rows) and not (gathered one by one)."""
    _tumbling_chains(tmp_path, reversed_bonds=order == "gathered")
    dumps = {}
    for kernel in ("blocks", "scalar", "baseline"):
        deck = tmp_path / f"in.{kernel}"
        deck.write_text(
            HEADER
            + f"""read_data data
bond_style parallel events {kernel}.events kernel {kernel}
bond_coeff 1 {KN} {KT} 3e3 3e3 radius {RADIUS} damp 0.1 {kink}
communicate single vel yes
neighbor 0.0005 bin
fix integr all nve/sphere
timestep {DT}
compute nb all bond/parallel
thermo_style custom step c_nb[1] c_nb[2] c_nb[6]
thermo 500
run 3000
write_dump all custom {kernel}.dump id x y z vx vy vz omegax omegay omegaz modify sort id """
            + 'format "%d' + " %.17g" * 9 + '"\n'
        )
        run_liggghts(deck, tmp_path, timeout_s=60, binary=binary, log_name=f"log.{kernel}")
        dumps[kernel] = (tmp_path / f"{kernel}.dump").read_text().splitlines()[9:]
    broken = events(tmp_path / "blocks.events")
    assert broken == events(tmp_path / "scalar.events") == events(tmp_path / "baseline.events")
    assert 0 < len(broken) < 88 * 0.8  # some bonds broke, most did not
    if kink:
        assert any(e["mode"] == "kink" for e in broken)
    assert len(dumps["blocks"]) == 96
    assert dumps["blocks"] == dumps["scalar"] == dumps["baseline"]


def test_four_bond_blocks_equal_the_scalar_loop_in_a_straw_heap(
    binary: Path, tmp_path: Path
) -> None:
    """In a heap the straws touch, so a sphere's force already holds its contacts when the
    bonds add theirs, and the order of those additions shows in the last bits. The bench's
    bonded heap (its calibration-deck header keeps the atoms in chain order) gives the same
    state after 400 steps with four bonds at a time as with one."""
    from bench import bonds

    chain, dt = bonds.heap_straw("coarse")
    states = {}
    for kernel in ("blocks", "scalar"):
        work = tmp_path / kernel
        work.mkdir()
        deck = bonds.deck("bonded", chain, 30, 400, dt, work)
        text = deck.read_text()
        assert "sort 0 0" in text
        text = text.replace("bond_style parallel events",
                            f"bond_style parallel kernel {kernel} events")
        deck.write_text(
            text
            + "write_dump all custom final.dump id x y z vx vy vz omegax omegay omegaz modify "
            + 'sort id format "%d' + " %.17g" * 9 + '"\n'
        )
        run_liggghts(deck, work, timeout_s=120, binary=binary)
        contacts = [row["ncontact"] for row in thermo_tables(work / "log.liggghts")[-1]]
        assert max(contacts) > 100  # the straws do touch
        states[kernel] = (work / "final.dump").read_text().splitlines()[9:]
    assert len(states["blocks"]) == 30 * chain.sphere_count
    assert states["blocks"] == states["scalar"]
