"""The rendered deck: a golden file for a fixed spec, and each switch changes one place."""

from __future__ import annotations

import difflib
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import trimesh

from solver.dem.model.flail import bodies, trailing_angle_rad
from solver.dem.model.plan import plan_run
from solver.dem.model.prepare import prepare_run
from solver.dem.model.spec import parse_spec

GOLDEN = Path(__file__).parent / "golden"
BASE = {"rotor_speed_rpm": 2000, "forward_speed_m_s": 0.87, "clearance_cm": 10.5, "seed": 3}


def _deck(tmp_path: Path, name: str, **extra: Any) -> str:
    return prepare_run(parse_spec({**BASE, **extra}), tmp_path / name).deck.read_text()


def test_rendered_deck_matches_the_golden_file(tmp_path: Path) -> None:
    deck = _deck(tmp_path, "golden")
    golden = GOLDEN / "smoke_2000rpm_0.87ms_10.5cm.in"
    if os.environ.get("DEMDOE_UPDATE_GOLDEN") == "1":
        golden.write_text(deck)
    assert deck == golden.read_text(), "".join(difflib.unified_diff(
        golden.read_text().splitlines(True), deck.splitlines(True), "golden", "rendered"))


def _changed(a: str, b: str) -> list[str]:
    return [ln for ln in difflib.unified_diff(a.splitlines(), b.splitlines(), n=0, lineterm="")
            if ln[:1] in "+-" and not ln.startswith(("+++", "---"))]


SWITCHES: dict[str, tuple[dict[str, Any], tuple[str, ...]]] = {
    "wet_adhesion": ({"enabled": False}, ("# switch: wet_adhesion", "fix m_coh",
                                          "pair_style")),
    "air_drag": ({"enabled": True}, ("# switch: air_drag", "fix drag")),
    "moisture_bonds": ({"enabled": True, "moisture_pct": 70}, ("# switch: moisture_bonds",
                                                                "bond_coeff")),
    "straw_ground": ({"enabled": True}, ("# switch: straw_ground", "fix m_mu", "fix m_rr",
                                         "fix m_cor")),
    "swinging_flails": ({"enabled": True}, ("# switch: ", "fix rotor ")),
    "blade_wear": ({"enabled": True}, ("# switch: ", "fix rotor ")),
}


@pytest.mark.parametrize("name", sorted(SWITCHES))
def test_each_switch_changes_the_deck_in_its_own_place(tmp_path: Path, name: str) -> None:
    value, allowed = SWITCHES[name]
    base = _deck(tmp_path, "base")
    other = _deck(tmp_path, name, physics={name: value})
    changed = _changed(base, other)
    assert changed, f"{name} changed nothing"
    for line in changed:
        assert line[1:].startswith(allowed), f"{name} changed {line!r}"


def test_rotor_inflow_changes_only_the_air_drag_lines(tmp_path: Path) -> None:
    """The updraft under the rotor is the drag fix's own arguments: U = ratio x tip speed,
    under the tip circle about the rotor axis."""
    still = _deck(tmp_path, "still", physics={"air_drag": {"enabled": True}})
    drawn = _deck(tmp_path, "drawn", physics={"air_drag": {"enabled": True,
                                                           "rotor_inflow_ratio": 0.2}})
    changed = _changed(still, drawn)
    assert changed
    for line in changed:
        assert line[1:].startswith(("# switch: air_drag", "fix drag")), line
    omega = BASE["rotor_speed_rpm"] * 2 * math.pi / 60
    fix = next(ln for ln in drawn.splitlines() if ln.startswith("fix drag")).split()
    still_fix = next(ln for ln in still.splitlines() if ln.startswith("fix drag")).split()
    assert fix[:5] == still_fix == ["fix", "drag", "active", "air/drag", still_fix[4]]
    assert fix[5] == "updraft"
    updraft, radius, axis_x, axis_z = (float(w) for w in fix[6:10])
    assert updraft == pytest.approx(0.2 * omega * 0.25, rel=1e-6)
    geometry = plan_run(parse_spec(BASE)).geometry
    assert radius == pytest.approx(geometry.blade_tip_radius_m)
    assert axis_x == 0.0
    assert axis_z == pytest.approx(geometry.tip_ground_gap_m + geometry.blade_tip_radius_m)


def test_non_steady_feed_changes_only_the_release_loop(tmp_path: Path) -> None:
    base = _deck(tmp_path, "base")
    other = _deck(tmp_path, "fluct", physics={"non_steady_feed": {"enabled": True,
                                                                  "period_s": 0.1}})
    loop = base.index("# release loop")
    assert other[:loop] == base[:loop]
    assert other[loop:] != base[loop:]


@pytest.mark.parametrize("geometry", [{}, {"stationary_blade_reach_m": 0.04}])
def test_wear_changes_the_rotor_and_nothing_else_of_the_machine(
        tmp_path: Path, geometry: dict[str, float]) -> None:
    """Counter-knives too stay where they were mounted while the tips wear back."""
    base = {**BASE, "geometry": geometry}
    new = prepare_run(parse_spec(base), tmp_path / "new")
    worn = prepare_run(parse_spec({**base, "physics": {"blade_wear": {"enabled": True}}}),
                       tmp_path / "worn")
    for part in ("housing.stl", "stationary_blades.stl", "ground.stl"):
        assert (new.run_dir / "mesh" / part).read_text() == \
            (worn.run_dir / "mesh" / part).read_text()
    assert (new.run_dir / "mesh" / "rotor.stl").read_text() != \
        (worn.run_dir / "mesh" / "rotor.stl").read_text()


def test_swinging_flails_trail_back_about_their_pins(tmp_path: Path) -> None:
    physics = {"swinging_flails": {"enabled": True, "tip_load_n": 1000}}
    swung = prepare_run(parse_spec({**BASE, "physics": physics}), tmp_path / "swung")
    theta = math.radians(swung.flail_trailing_deg or 0.0)
    assert 0.05 < theta < math.radians(60)
    rigid = trimesh.load_mesh(swung.run_dir / "mesh" / "rotor_periodic.stl", file_type="stl")
    moved = trimesh.load_mesh(swung.run_dir / "mesh" / "rotor_swung.stl", file_type="stl")
    axis_z = swung.geometry.rotor_axis.point[2]
    pin_r = 0.12
    for a, b in zip(bodies(rigid), bodies(moved), strict=True):
        ca, cb = a.bounds.mean(axis=0), b.bounds.mean(axis=0)
        ra = np.hypot(ca[0], ca[2] - axis_z)
        if ra < 0.04:
            continue  # the tube
        # the blade's outer point turned by -theta about the pin (against up-cut rotation)
        ang = math.atan2(ca[2] - axis_z, ca[0])
        pin = np.array([pin_r * math.cos(ang), pin_r * math.sin(ang)])
        va = np.array([ca[0], ca[2] - axis_z]) - pin
        vb = np.array([cb[0], cb[2] - axis_z]) - pin
        turn = math.atan2(va[0] * vb[1] - va[1] * vb[0], va @ vb)
        # up-cut turns positively about -y, i.e. from +x towards +z: trailing is negative
        assert turn == pytest.approx(-theta, abs=1e-6)


def test_faster_rotor_means_less_trailing() -> None:
    plan = plan_run(parse_spec(BASE))
    switch = plan.spec.physics.swinging_flails
    slow = trailing_angle_rad(plan.geometry, switch, 1800 * math.pi / 30, 7865)
    fast = trailing_angle_rad(plan.geometry, switch, 2200 * math.pi / 30, 7865)
    assert fast < slow
    # tan(theta) scales with 1/omega^2
    assert math.tan(slow) / math.tan(fast) == pytest.approx((2200 / 1800) ** 2)


def test_deck_never_contains_user_text(tmp_path: Path) -> None:
    deck = _deck(tmp_path, "x", params_file=None)
    assert "shell" not in deck and "python" not in deck
    with pytest.raises(Exception):  # noqa: B017 - pydantic refuses text where numbers go
        parse_spec({**BASE, "rotor_speed_rpm": "2000\nshell rm -rf /"})


def test_the_study_preset_deck_takes_its_bins_and_its_stiffened_contact(
        tmp_path: Path) -> None:
    small = {"fidelity": "study", "simulated_time_s": 0.02, "geometry": {"width_m": 0.1}}
    study = _deck(tmp_path, "study", **small)
    plan = plan_run(parse_spec({**BASE, **small}))
    neigh = [ln for ln in study.splitlines() if ln.startswith("neigh_modify")]
    assert neigh == ["neigh_modify    delay 0 exclude molecule all binsize 0.005"]
    e_line = next(ln for ln in study.splitlines() if "youngsModulus" in ln)
    assert float(e_line.split()[-3]) == pytest.approx(plan.materials.youngs_modulus[0],
                                                      rel=1e-8)
    assert plan.contact.factor > 10.0
    smoke = _deck(tmp_path, "smoke")
    assert "binsize 0.025" in smoke  # the coarse presets' own bins
