"""A preset's contact holds a blade strike: the modulus it needs, where it is applied, and a
real LIGGGHTS strike of a study-size sphere through the study's soft contact and not
through the stiffened one."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from solver.dem.adhesion import jkr_pull_off_force, pull_off
from solver.dem.calibration.strike import blade_strike
from solver.dem.coarse_grain import coarse_grain
from solver.dem.contact_stiffening import stiffen_contact
from solver.dem.materials import DemParameters, effective_modulus
from solver.dem.model.fidelity import IMPACT_OVERLAP_LIMIT, PRESETS
from solver.dem.model.plan import plan_run
from solver.dem.model.spec import parse_spec
from solver.dem.simulate import simulate
from solver.dem.straw import study_chain
from solver.dem.timestep import hertz_max_overlap
from solver.errors import InputError

PARAMS = DemParameters()
FINE = study_chain(PARAMS)
COARSE = coarse_grain(FINE, 3.3e-3)
V = 2400 * 2 * math.pi / 60 * 0.25  # the reference strike, 62.8 m/s
BASE = {"rotor_speed_rpm": 2000, "forward_speed_m_s": 1.0, "clearance_cm": 10.0}


def _overlap(params: DemParameters, chain_radius: float, mass: float) -> float:
    e_star = effective_modulus(params.straw_youngs_modulus, params.straw_poisson_ratio,
                               params.blade_youngs_modulus, params.blade_poisson_ratio)
    return hertz_max_overlap(mass, chain_radius, e_star, V) / chain_radius


def test_the_raised_modulus_presses_a_sphere_in_exactly_to_the_limit() -> None:
    st = stiffen_contact(FINE, PARAMS, V, 0.5)
    assert st.study_impact_overlap > 2.0 and st.factor > 10.0
    stiff = st.applied_to(PARAMS)
    assert _overlap(stiff, FINE.contact_radius, FINE.sphere_mass) == pytest.approx(0.5, 1e-9)
    assert st.impact_overlap == pytest.approx(0.5, rel=1e-9)
    # only the contact modulus changes
    assert stiff.model_dump(exclude={"straw_shear_modulus"}) == PARAMS.model_dump(
        exclude={"straw_shear_modulus"})


def test_a_contact_that_already_holds_is_never_softened_and_none_leaves_it() -> None:
    assert stiffen_contact(COARSE, PARAMS, V, 0.65).factor == 1.0
    assert stiffen_contact(COARSE, PARAMS, V, 0.3).factor > 1.0
    assert stiffen_contact(FINE, PARAMS, V, None).factor == 1.0


def test_an_impossible_limit_is_refused_naming_the_field() -> None:
    with pytest.raises(InputError) as err:
        stiffen_contact(FINE, PARAMS, 1e4, 1e-4)  # even rigid straw on steel sinks deeper
    assert err.value.field == "impact_overlap_limit"


def test_the_coarse_presets_are_unchanged_and_the_study_preset_is_stiffened() -> None:
    for name in ("smoke", "bench"):
        plan = plan_run(parse_spec({**BASE, "fidelity": name}))
        assert plan.contact.factor == 1.0, name
        assert plan.materials.youngs_modulus[0] == PARAMS.straw_youngs_modulus
    study = plan_run(parse_spec({**BASE, "fidelity": "study"}))
    assert PRESETS["study"].impact_overlap_limit == IMPACT_OVERLAP_LIMIT
    assert study.contact.impact_overlap == pytest.approx(IMPACT_OVERLAP_LIMIT, rel=1e-9)
    assert study.time_steps.impact_overlap <= IMPACT_OVERLAP_LIMIT * (1 + 1e-9)
    e_used = study.materials.youngs_modulus[0]
    assert e_used == pytest.approx(study.contact.factor * PARAMS.straw_youngs_modulus)
    # the field surface by the same factor: every straw contact stiffens alike
    bench = plan_run(parse_spec({**BASE, "fidelity": "bench"}))
    soil = bench.materials.youngs_modulus[2]
    assert study.materials.youngs_modulus[2] == pytest.approx(study.contact.factor * soil)
    assert study.summary()["contact"]["stiffening_factor"] == study.contact.factor


def test_the_wet_adhesion_keeps_its_pull_off_force_on_the_stiffer_contact() -> None:
    study = plan_run(parse_spec({**BASE, "fidelity": "study"}))
    rc = study.chain.contact_radius
    e_s = study.materials.youngs_modulus[0]
    nu = PARAMS.straw_poisson_ratio
    k = study.materials.cohesion_energy_density[0][0]
    force = pull_off("sjkr2", k, rc, rc, effective_modulus(e_s, nu, e_s, nu)).force
    target = jkr_pull_off_force(PARAMS.jkr_surface_energy_straw_straw, rc / 2.0)
    assert force == pytest.approx(target, rel=1e-6)


def test_a_study_size_sphere_goes_through_the_blade_unless_the_contact_is_stiffened(
        tmp_path: Path) -> None:
    soft = blade_strike(FINE, PARAMS, V, tmp_path / "soft")
    assert soft.passed_through and soft.rebound_velocity_m_s > 0.0
    st = stiffen_contact(FINE, PARAMS, V, IMPACT_OVERLAP_LIMIT)
    held = blade_strike(FINE, st.applied_to(PARAMS), V, tmp_path / "held")
    coarse = blade_strike(COARSE, PARAMS, V, tmp_path / "coarse")
    for r in (held, coarse):
        assert not r.passed_through and r.rebound_velocity_m_s < 0.0
        # damping only makes the strike shallower than the elastic Hertz prediction
        assert 0.3 * IMPACT_OVERLAP_LIMIT < r.deepest_overlap_fraction < IMPACT_OVERLAP_LIMIT
    # the stiffened fine sphere meets the blade as the coarse one does: same restitution
    assert held.rebound_velocity_m_s == pytest.approx(coarse.rebound_velocity_m_s, rel=0.02)


def test_a_study_size_deck_runs_in_liggghts_with_its_stiffened_contact(tmp_path: Path) -> None:
    # a 0.1 m slice for 5 ms (one stem: the feed four times denser than the study's 300
    # stems/m2, so that so short a run releases one): the study preset's own deck (bins,
    # moduli, step) is accepted and integrates; the straw does not reach the rotor in that time
    spec = parse_spec({**BASE, "fidelity": "study", "simulated_time_s": 0.005,
                       "feed": {"stem_density_per_m2": 1200.0},
                       "geometry": {"width_m": 0.1, "inlet_start_m": 0.41,
                                    "inlet_length_m": 0.06}})
    result = simulate(spec, tmp_path / "study")
    assert result.status == "completed"
    saved = json.loads((tmp_path / "study" / "result.json").read_text())
    assert saved["plan"]["contact"]["stiffening_factor"] == pytest.approx(
        plan_run(spec).contact.factor)
    assert saved["plan"]["time_step_s"] < 1e-6
