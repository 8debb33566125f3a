"""The discrepancy workflow's DEM effect simulator: each candidate's strength lands in the
run specification where the switch reads it, and a switch's signature is a real LIGGGHTS
run (smoke fidelity; blade wear, whose effect a smoke run shows: docs/device-model.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from solver.dem.model.plan import plan_run
from solver.dem.model.prepare import prepare_run
from solver.dem.model.spec import parse_spec
from solver.dem.simulate import load_result
from solver.discrepancy.dem import CANDIDATES, DemEffects
from solver.discrepancy.simulators import effect_simulator
from solver.study import Study, study_from_mapping

DOC = {
    "name": "smoke-discrepancy",
    "factors": [{"name": "rotor_speed", "low": 1800, "high": 2200, "unit": "rpm"},
                {"name": "forward_speed", "low": 0.8, "high": 1.2, "unit": "m/s"},
                {"name": "clearance", "low": 8, "high": 12, "unit": "cm"}],
    "design": {"type": "full_factorial", "levels": 2},
    "responses": [{"name": "chopping_rate", "unit": "%"}, {"name": "bonds_broken"}],
    "simulation": {"fidelity": "smoke",
                   "responses": {"chopping_rate": "chopping_rate_pct",
                                 "bonds_broken": "bonds_broken"},
                   "run": {"dumps": "none", "feed": {"stem_density_per_m2": 600},
                           "params": {"bond_normal_strength": 8.0e6}}},
}


@pytest.fixture()
def study() -> Study:
    return study_from_mapping(DOC)


def test_strengths_land_in_the_run_specification(study: Study, tmp_path: Path) -> None:
    sim = effect_simulator(study, work=tmp_path)
    assert isinstance(sim, DemEffects)
    assert {c.name for c in sim.candidates()} == set(CANDIDATES)
    point = {"rotor_speed": 2000.0, "forward_speed": 1.0, "clearance": 10.0}
    base = parse_spec(sim.spec_data(point, {}, 3))
    assert base.physics.enabled() == ["wet_adhesion"] and base.seed == 3
    assert base.params["bond_normal_strength"] == 8.0e6
    worn = parse_spec(sim.spec_data(point, {"blade_wear": 12.0}, 3))
    assert worn.physics.blade_wear.enabled and worn.physics.blade_wear.worn_length_mm == 12.0
    wet = parse_spec(sim.spec_data(point, {"moisture_bonds": -10.0}, 3))
    assert wet.physics.moisture_bonds.moisture_pct == pytest.approx(52.45)
    # an existing parameter: relative to the study's own value (its run.params here)
    weak = parse_spec(sim.spec_data(point, {"bond_strength": -0.25}, 3))
    assert weak.params["bond_contact_range_factor"] == pytest.approx(0.75)
    assert weak.params["bond_normal_strength"] == 8.0e6
    assert parse_spec(sim.spec_data(point, {"blade_wear": 0.0}, 3)).key() == base.key()


POINT = {"rotor_speed": 2000.0, "forward_speed": 1.0, "clearance": 10.0}


def test_bond_strength_scales_the_break_strength_of_the_deck(study: Study,
                                                             tmp_path: Path) -> None:
    """-25 % bond strength is -25 % of both break strengths written in bond_coeff (the
    contact range's, which is what breaks the study's straw), at the same stiffness."""
    sim = DemEffects(study, tmp_path)
    base = plan_run(parse_spec(sim.spec_data(POINT, {}, 3))).chain.bond
    weak = plan_run(parse_spec(sim.spec_data(POINT, {"bond_strength": -0.25}, 3))).chain.bond
    assert weak.normal_strength / base.normal_strength == pytest.approx(0.75, rel=1e-12)
    assert weak.tangential_strength / base.tangential_strength == pytest.approx(0.75,
                                                                                rel=1e-12)
    assert (weak.normal_stiffness, weak.tangential_stiffness, weak.radius) == (
        base.normal_stiffness, base.tangential_stiffness, base.radius)


def _inputs(sim: DemEffects, effects: dict[str, float], run_dir: Path) -> dict[str, bytes]:
    """Every input file a run of these effects hands LIGGGHTS (deck, data file, meshes)."""
    prepare_run(parse_spec(sim.spec_data(POINT, effects, 3)), run_dir)
    return {str(f.relative_to(run_dir)): f.read_bytes()
            for f in sorted(run_dir.rglob("*")) if f.is_file() and f.name != "spec.json"}


@pytest.mark.parametrize("name", sorted(CANDIDATES))
def test_every_candidate_changes_what_liggghts_is_given(study: Study, tmp_path: Path,
                                                        name: str) -> None:
    """A candidate at its first trial strength must change the run's inputs; an inert one
    (bond_strength once was: docs/discrepancy.md) would give every signature exactly 0."""
    sim = DemEffects(study, tmp_path)
    base = _inputs(sim, {}, tmp_path / "base")
    strength = CANDIDATES[name][0].trial_strengths[0]
    changed = _inputs(sim, {name: strength}, tmp_path / name)
    assert changed != base, f"{name} at {strength:g} leaves the deck, data and meshes as they were"


@pytest.mark.liggghts
def test_a_weaker_bond_breaks_differently_in_liggghts(study: Study, tmp_path: Path,
                                                      binary: Path) -> None:
    """One smoke pair, same seed: the study's model and its bonds 25 % weaker."""
    sim = DemEffects(study, tmp_path, jobs=2)
    x = np.array([[2000.0, 1.0, 10.0]])
    base, weak = sim.simulate_many([(x, {}, [1]), (x, {"bond_strength": -0.25}, [1])])
    assert len(list(tmp_path.iterdir())) == 2
    assert (weak["bonds_broken"][0, 0], weak["chopping_rate"][0, 0]) != (
        base["bonds_broken"][0, 0], base["chopping_rate"][0, 0])


@pytest.mark.liggghts
def test_a_signature_is_a_real_run(study: Study, tmp_path: Path, binary: Path) -> None:
    sim = DemEffects(study, tmp_path, jobs=2)
    x = np.array([[2000.0, 1.0, 10.0]])
    both = sim.simulate(np.vstack([x, x]), {}, [1])  # the same run twice: one directory
    assert len(list(tmp_path.iterdir())) == 1
    worn = sim.simulate(x, {"blade_wear": 30.0}, [1])
    assert len(list(tmp_path.iterdir())) == 2
    assert both["chopping_rate"][0, 0] == both["chopping_rate"][1, 0]
    # 30 mm worn off the tips: fewer bonds broken, less straw chopped (as the switch's test)
    assert worn["bonds_broken"][0, 0] < both["bonds_broken"][0, 0]
    assert worn["chopping_rate"][0, 0] < both["chopping_rate"][0, 0]
    docs = [load_result(d) for d in tmp_path.iterdir()]
    assert sorted(bool(d and d["physics"]["switches"]["blade_wear"]["enabled"])
                  for d in docs) == [False, True]
    again = sim.simulate(x, {"blade_wear": 30.0}, [1])  # reused, not re-run
    assert again["chopping_rate"][0, 0] == worn["chopping_rate"][0, 0]


@pytest.mark.liggghts
def test_a_service_run_of_an_investigation_is_the_in_process_simulation(
        study: Study, tmp_path: Path, binary: Path) -> None:
    """The worker's run of an investigation's point (solver/discrepancy/variant.py) is a
    real LIGGGHTS run of the very specification the in-process workflow simulates (same
    key, so DemEffects would reuse it), with the effect on, in the run's own directory."""
    from solver.discrepancy.variant import DemVariant, point_backend

    variant = point_backend(study, {"effects": {"blade_wear": 30.0}, "seed": 1})
    assert isinstance(variant, DemVariant)
    point = {"rotor_speed": 2000.0, "forward_speed": 1.0, "clearance": 10.0}
    run = tmp_path / "run-1"
    out = variant.run(point, run)
    done = load_result(run)
    assert done is not None and done["status"] == "completed"
    sim = DemEffects(study, tmp_path / "work")
    assert done["key"] == parse_spec(sim.spec_data(point, {"blade_wear": 30.0}, 1)).key()
    assert done["physics"]["switches"]["blade_wear"]["enabled"]
    assert out == {r: float(done["responses"][o]) for r, o in sim.block.responses.items()}
