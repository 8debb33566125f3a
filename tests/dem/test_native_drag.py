"""fix air/drag in our LIGGGHTS build: F = c |u - v| (u - v), still air or the rotor's updraft.

One coarse straw sphere (the bench's 6.6 mm sphere of straw density) falls or is carried
in an otherwise empty box; each deck runs in milliseconds.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from solver.dem.runner import LiggghtsFailed, run_liggghts

pytestmark = pytest.mark.liggghts

DIAMETER = 6.6e-3  # m
DENSITY = 111.2  # kg/m^3
MASS = DENSITY * math.pi / 6 * DIAMETER**3
C = 3.2e-5  # kg/m: 1/2 rho Cd Do L of a coarse segment
GRAVITY = 9.81
TERMINAL = math.sqrt(MASS * GRAVITY / C)  # 2.27 m/s
TIP_RADIUS, AXIS_Z = 0.25, 0.30  # the rotor's tip circle: its lowest point 50 mm up


def _run(binary: Path, tmp_path: Path, start: tuple[float, float, float], drag: str,
         steps: int = 30000, every: int = 1000) -> list[tuple[float, float, float]]:
    """Rows (vz, drag force z, z) every `every` steps of one sphere released at rest."""
    deck = tmp_path / "in.drag"
    deck.write_text(f"""units si
atom_style sphere
atom_modify map array sort 0 0
boundary f f f
region box block -1 1 -1 1 -10 10 units box
create_box 1 box
create_atoms 1 single {start[0]} {start[1]} {start[2]} units box
set atom 1 diameter {DIAMETER} density {DENSITY}
fix integr all nve/sphere
fix grav all gravity {GRAVITY} vector 0 0 -1
fix drag all {drag}
timestep 1e-4
variable vz equal vz[1]
variable z equal z[1]
thermo_style custom step v_vz f_drag[3] v_z
thermo_modify format float %.12g
thermo {every}
run {steps}
""")
    run_liggghts(deck, tmp_path, timeout_s=60, binary=binary)
    rows, table = [], False
    for line in (tmp_path / "log.liggghts").read_text().splitlines():
        words = line.split()
        if words[:1] == ["Step"]:
            table = True
        elif table and line.startswith("Loop time"):
            break
        elif table and len(words) == 4:
            rows.append((float(words[1]), float(words[2]), float(words[3])))
    return rows


def test_a_sphere_falls_at_its_terminal_speed_in_still_air(binary: Path,
                                                           tmp_path: Path) -> None:
    rows = _run(binary, tmp_path, (0.0, 0.0, 8.0), f"air/drag {C}")
    vz, drag, _ = rows[-1]
    assert vz == pytest.approx(-TERMINAL, rel=1e-4)  # sqrt(m g / c)
    assert drag == pytest.approx(MASS * GRAVITY, rel=1e-4)  # the drag bears the weight
    assert rows[1][0] > -TERMINAL  # and it got there from rest, not at once


def test_the_updraft_under_the_rotor_carries_a_sphere_up(binary: Path,
                                                        tmp_path: Path) -> None:
    """Under the tip circle the air rises at U: a sphere released at rest on the ground
    there starts up at c U^2 / m - g, rises to the circle, where the updraft ends, and
    comes to hover there."""
    updraft = 5.0
    rows = _run(binary, tmp_path, (0.1, 0.0, 0.005),
                f"air/drag {C} updraft {updraft} {TIP_RADIUS} 0 {AXIS_Z}", every=10)
    vz, drag, _ = rows[1]  # after 1 ms: the drag has hardly changed
    assert vz == pytest.approx((C * updraft**2 / MASS - GRAVITY) * 1e-3, rel=0.02)
    assert drag == pytest.approx(C * updraft**2, rel=0.02)
    circle = AXIS_Z - math.sqrt(TIP_RADIUS**2 - 0.1**2)  # 71 mm up at x = 0.1
    assert max(r[2] for r in rows) > circle  # it reached the circle
    late = [r[2] for r in rows[len(rows) // 2:]]
    assert max(late) - min(late) < 0.01 and abs(late[-1] - circle) < 0.01  # and hovers


def test_beside_the_rotor_the_air_is_still(binary: Path, tmp_path: Path) -> None:
    rows = _run(binary, tmp_path, (0.3, 0.0, 0.2),
                f"air/drag {C} updraft 5.0 {TIP_RADIUS} 0 {AXIS_Z}", steps=1000)
    assert rows[-1][0] < 0.0  # |x| > R: it falls


@pytest.mark.parametrize("args", ["air/drag 0", "air/drag 1e-5 updraft -1 0.25 0 0.3",
                                  "air/drag 1e-5 updraft 1 0 0 0.3", "air/drag 1e-5 wind 1"])
def test_bad_arguments_are_refused(binary: Path, tmp_path: Path, args: str) -> None:
    with pytest.raises(LiggghtsFailed, match="air/drag"):
        _run(binary, tmp_path, (0.0, 0.0, 1.0), args, steps=10)
