"""Run specification, fidelity presets and plan: bad input is refused before LIGGGHTS."""

from __future__ import annotations

import math
from typing import Any

import pytest

from solver.dem.materials import DemParameters
from solver.dem.model.fidelity import PRESETS
from solver.dem.model.plan import plan_run
from solver.dem.model.spec import parse_spec
from solver.dem.straw import study_chain
from solver.errors import InputError

BASE = {"rotor_speed_rpm": 2000, "forward_speed_m_s": 0.87, "clearance_cm": 10.5}


def _field_of(data: dict[str, Any]) -> str | None:
    with pytest.raises(InputError) as info:
        plan_run(parse_spec(data))
    return info.value.field


@pytest.mark.parametrize(("change", "field"), [
    ({"rotor_speed_rpm": -100}, "rotor_speed_rpm"),
    ({"forward_speed_m_s": 0}, "forward_speed_m_s"),
    ({"clearance_cm": -1}, "clearance_cm"),
    ({"fidelity": "ultra"}, "fidelity"),
    ({"clearance_cm": 5.0, "geometry": {"stationary_blade_reach_m": None}},
     "clearance_cm"),  # 1 cm left past the stationary blades in line with the rows
    ({"geometry": {"clearance_m": 0.1}}, "geometry"),
    ({"geometry": {"blade_length_m": 0.5}}, "geometry.blade_length_m"),
    ({"physics": {"air_drag": {"enabled": True, "drag_coefficient": -1}}},
     "physics.air_drag.drag_coefficient"),
    ({"physics": {"air_drag": {"enabled": True, "rotor_inflow_ratio": 1.5}}},
     "physics.air_drag.rotor_inflow_ratio"),
    ({"physics": {"warp_drive": {}}}, "physics.warp_drive"),
    ({"feed": {"stem_density_per_m2": 90000}, "forward_speed_m_s": 5.0}, "forward_speed_m_s"),
    ({"time_step_s": 5e-4}, "time_step_s"),
    ({"simulated_time_s": 0.01}, "simulated_time_s"),  # 0.26 stems: nothing to feed
    ({"params": {"bond_normal_strength": -1}}, "params.bond_normal_strength"),
    ({"geometry": {"blade_length_m": 0.055},
      "physics": {"blade_wear": {"enabled": True, "worn_length_mm": 50}}},
     "physics.blade_wear.worn_length_mm"),
])
def test_bad_input_names_the_field(change: dict[str, Any], field: str) -> None:
    assert _field_of({**BASE, **change}) == field


def test_counter_knives_leave_the_clearance_free() -> None:
    """In line, a 5 cm clearance leaves 1 cm past the blades (refused above); the default
    counter-knives between the rows take none of it, so the same clearance plans."""
    plan = plan_run(parse_spec({**BASE, "clearance_cm": 5.0}))
    assert plan.geometry.stationary_blade_reach_m == pytest.approx(0.04)
    assert plan.geometry.clearance_m == pytest.approx(0.05)


def test_spec_key_is_stable_and_follows_every_field() -> None:
    a = parse_spec(BASE)
    assert a.key() == parse_spec(dict(BASE)).key()
    assert a.key() != parse_spec({**BASE, "seed": 2}).key()
    assert a.key() != parse_spec(
        {**BASE, "physics": {"air_drag": {"enabled": True}}}).key()


def test_presets_keep_the_studys_straw() -> None:
    fine = study_chain(DemParameters()).properties()
    for name, preset in PRESETS.items():
        plan = plan_run(parse_spec({**BASE, "fidelity": name}))
        diff = fine.relative_differences(plan.chain.properties())
        assert max(abs(v) for v in diff.values()) < 1e-9, name
        assert plan.chain.geometric_radius == pytest.approx(preset.sphere_radius_mm / 1000)
        assert plan.geometry.width_m == preset.width_m
        assert plan.time_step_s <= plan.time_steps.critical


def test_every_preset_takes_the_recommended_step_and_the_study_its_two_seconds() -> None:
    # the study's own 2e-6 s leaves fewer than 10 steps per strike once its contact holds a
    # blade strike (tests/dem/test_contact_stiffening.py), so no preset fixes the step
    for name in PRESETS:
        plan = plan_run(parse_spec({**BASE, "fidelity": name}))
        assert plan.time_step_s == plan.time_steps.recommended, name
    study = plan_run(parse_spec({**BASE, "fidelity": "study"}))
    assert study.simulated_time_s == pytest.approx(2.0, rel=1e-6)
    assert study.time_steps.critical < 2e-6


def test_time_step_does_not_depend_on_rotor_speed_inside_the_study_box() -> None:
    steps = {plan_run(parse_spec({**BASE, "rotor_speed_rpm": a})).time_step_s
             for a in (1800, 2000, 2200)}
    assert len(steps) == 1


def test_feed_rate_is_stem_density_times_width_times_speed() -> None:
    plan = plan_run(parse_spec({**BASE, "fidelity": "bench"}))
    assert plan.feed_rate_stems_s == pytest.approx(300 * 0.2 * 0.87)


def test_moisture_switch_scales_bonds_exponentially() -> None:
    wet = plan_run(parse_spec({**BASE, "physics": {"moisture_bonds": {
        "enabled": True, "moisture_pct": 72.45, "strength_sensitivity_per_pct": -0.02,
        "stiffness_sensitivity_per_pct": -0.03}}}))
    dry = plan_run(parse_spec(BASE))
    assert wet.chain.bond.normal_strength / dry.chain.bond.normal_strength == pytest.approx(
        math.exp(-0.2))
    assert wet.chain.bond.tangential_stiffness / dry.chain.bond.tangential_stiffness == \
        pytest.approx(math.exp(-0.3))


def test_wear_keeps_the_housing_and_grows_the_clearance() -> None:
    worn = plan_run(parse_spec({**BASE, "physics": {"blade_wear": {"enabled": True,
                                                                   "worn_length_mm": 5}}}))
    new = plan_run(parse_spec(BASE))
    g0, g1 = new.geometry, worn.geometry
    assert g1.blade_tip_radius_m + g1.clearance_m == pytest.approx(
        g0.blade_tip_radius_m + g0.clearance_m)
    assert g1.clearance_m - g0.clearance_m == pytest.approx(0.005)
    assert g1.tip_ground_gap_m + g1.blade_tip_radius_m == pytest.approx(
        g0.tip_ground_gap_m + g0.blade_tip_radius_m)
    knives = {**BASE, "geometry": {"stationary_blade_reach_m": 0.04}}
    worn_k = plan_run(parse_spec({**knives, "physics": {"blade_wear": {
        "enabled": True, "worn_length_mm": 5}}})).geometry
    assert worn_k.stationary_blade_reach_m == pytest.approx(0.035)


def test_only_the_study_switch_is_on_by_default() -> None:
    spec = parse_spec(BASE)
    assert spec.physics.enabled() == ["wet_adhesion"]
    assert spec.physics.differs_from_study() == []
