"""The workflow finds an effect hidden in measured data without being told.

"Measured" trials come from the synthetic model with effects on (one, two, none, or one the
library lacks), at random settings and with noise the workflow is not given; it sees only
the CSV and the study (every effect off). The rates over hundreds of such trials are
bench/discrepancy.py's; here each case of the matrix is checked on fixed draws.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from solver.backends.synthetic import SyntheticBackend
from solver.discrepancy import Options, investigate, measured_from_text
from solver.discrepancy.hidden import random_settings, trials_csv, with_effects
from solver.errors import InputError
from solver.study import Study
from tests.solver.discrepancy.conftest import NOISE

# strengths at which each effect moves the responses by well over twice the noise
STRONG = {"wet_adhesion": 0.9, "air_drag": 0.16, "moisture_bonds": 16.0,
          "swinging_flails": 0.9, "straw_ground": 0.9, "non_steady_feed": 0.9,
          "blade_wear": 8.0, "bond_strength": 0.35, "straw_friction": -0.4}
OUT_OF_LIBRARY = {"signature": {"chopping_rate": {"ABC": 3.0, "B^3": -2.0},
                                "throwing_cv": {"A^2": 0.4}}}


def hide(study: Study, truth: SyntheticBackend, effects: dict[str, float], *, seed: int,
         settings: int = 12, replicates: int = 3, scale: float = 1.0,
         holdout: int = 4, sim: SyntheticBackend | None = None) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    x = random_settings(study, settings, rng)
    noise = {r: scale * sd for r, sd in NOISE.items()}
    text = trials_csv(study, truth, x, effects, noise, replicates, rng)
    return investigate(study, measured_from_text(text, study), sim or truth,
                       Options(seeds=3, holdout=holdout))


@pytest.mark.parametrize("effect", sorted(STRONG))
def test_each_effect_alone_is_named_and_the_gap_shrinks(
        synthetic_study: Study, synthetic: SyntheticBackend, effect: str) -> None:
    doc = hide(synthetic_study, synthetic, {effect: STRONG[effect]}, seed=11)
    assert doc["significant"]
    assert (doc["verdict"], doc["effect"]) == ("named", effect)
    cand = next(c for c in doc["candidates"] if c["name"] == effect)
    assert cand["delta_bic"] == 0.0
    assert cand["strength"] == pytest.approx(STRONG[effect], rel=0.35)
    (param, value), = doc["calibrated"].items()
    assert param.startswith(effect + ".")
    assert value == pytest.approx(STRONG[effect], rel=0.35)
    g = doc["gap_standardised"]
    assert g["shrink"] <= 0.5, g
    assert len(doc["heldout"]) == 4 and doc["gap_on"] == "heldout"
    held = {tuple(p["settings"].values()) for p in doc["gap_after"]["chopping_rate"]["points"]}
    assert held == {tuple(s.values()) for s in doc["heldout"]}


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_null_data_names_nothing(synthetic_study: Study, synthetic: SyntheticBackend,
                                 seed: int) -> None:
    doc = hide(synthetic_study, synthetic, {}, seed=seed)
    assert doc["verdict"] == "none" and doc["effect"] is None
    assert doc["gap_after"] is None and doc["calibrated"] == {}


def test_a_pair_is_named_as_a_pair(synthetic_study: Study, synthetic: SyntheticBackend
                                   ) -> None:
    doc = hide(synthetic_study, synthetic, {"straw_ground": 0.8, "swinging_flails": 0.8},
               seed=3)
    assert doc["verdict"] == "named"
    assert set(doc["effect"].split("+")) == {"straw_ground", "swinging_flails"}
    assert set(doc["calibrated"]) == {"straw_ground.friction",
                                      "swinging_flails.trailing_scale"}
    assert doc["gap_standardised"]["shrink"] <= 0.5


@pytest.mark.parametrize("seed", [3, 4])
def test_an_effect_outside_the_library_is_not_blamed_on_one_inside(
        synthetic_study: Study, synthetic: SyntheticBackend, seed: int) -> None:
    truth = with_effects(synthetic_study, {"unmodelled": OUT_OF_LIBRARY})
    doc = hide(synthetic_study, truth, {"unmodelled": 1.0}, seed=seed, sim=synthetic)
    assert doc["significant"]
    assert doc["verdict"] == "none"
    assert doc["reason"] in ("unexplained_residual", "no_candidate_explains")
    assert doc["unexplained"]["p_fit"] < 0.01


def test_noise_levels_decide_between_naming_and_not(synthetic_study: Study,
                                                    synthetic: SyntheticBackend) -> None:
    quiet = hide(synthetic_study, synthetic, {"straw_ground": 0.5}, seed=5, scale=0.5)
    loud = hide(synthetic_study, synthetic, {"straw_ground": 0.5}, seed=5, scale=6.0)
    assert (quiet["verdict"], quiet["effect"]) == ("named", "straw_ground")
    # buried in noise six times larger: it must not be named (least of all wrongly)
    assert loud["verdict"] == "none"


def test_few_points_are_never_wrongly_named(synthetic_study: Study,
                                            synthetic: SyntheticBackend) -> None:
    many = hide(synthetic_study, synthetic, {"blade_wear": 6.0}, seed=8, settings=16)
    assert (many["verdict"], many["effect"]) == ("named", "blade_wear")
    for seed in range(4):
        few = hide(synthetic_study, synthetic, {"blade_wear": 6.0}, seed=seed, settings=3,
                   replicates=2, holdout=0)
        assert few["gap_on"] == "training"
        if few["verdict"] == "named":
            assert few["effect"] == "blade_wear"
        elif few["verdict"] == "ambiguous":
            assert "blade_wear" in few["ambiguous_between"]


def test_signatures_equal_at_the_measured_settings_are_ambiguous(
        synthetic_study: Study) -> None:
    sim = dict(synthetic_study.simulation or {})
    sim["effects"] = {
        "lean": {"signature": {"chopping_rate": {"A": 2.0}}},
        "tilt": {"signature": {"chopping_rate": {"A": 2.0, "C": 2.0}}}}
    study = synthetic_study.model_copy(update={"simulation": sim})
    backend = SyntheticBackend.from_study(study)
    rng = np.random.default_rng(0)
    x = random_settings(study, 10, rng)
    x[:, 2] = 10.0  # every trial at the centre clearance: C never varies
    text = trials_csv(study, backend, x, {"lean": 1.0}, NOISE, 3, rng)
    doc = investigate(study, measured_from_text(text, study), backend, Options(holdout=2))
    assert doc["verdict"] == "ambiguous" and doc["effect"] is None
    assert set(doc["ambiguous_between"]) == {"lean", "tilt"}
    exp = doc["discriminating_experiment"]
    assert exp["settings"]["clearance"] in (8.0, 12.0)  # where they differ: C at an end
    assert exp["separation_sd"] > 3.0  # 2 x strength ~1 over noise 0.5
    # a bounded bench (bench/discrepancy_dem.py) skips the experiment's grid, nothing else:
    # the same verdict and tie, 27 settings x 2 seeds x (the study's model + the two tied)
    # fewer simulations
    bounded = investigate(study, measured_from_text(text, study), backend,
                          Options(holdout=2, discriminate=False))
    assert bounded["discriminating_experiment"] is None
    assert bounded["simulations"] == doc["simulations"] - 27 * 2 * 3
    assert {k: v for k, v in bounded.items() if k not in ("discriminating_experiment",
                                                           "simulations")} == \
        {k: v for k, v in doc.items() if k not in ("discriminating_experiment", "simulations")}


def test_effects_option_restricts_and_checks_names(synthetic_study: Study,
                                                   synthetic: SyntheticBackend) -> None:
    rng = np.random.default_rng(1)
    text = trials_csv(synthetic_study, synthetic, random_settings(synthetic_study, 9, rng),
                      {"straw_ground": 0.9}, NOISE, 2, rng)
    m = measured_from_text(text, synthetic_study)
    doc = investigate(synthetic_study, m, synthetic,
                      Options(effects=["air_drag", "blade_wear"], holdout=2))
    assert {c["name"] for c in doc["candidates"]} <= {"air_drag", "blade_wear",
                                                     "air_drag+blade_wear"}
    assert doc["verdict"] != "named" or doc["effect"] != "straw_ground"
    with pytest.raises(InputError) as err:
        investigate(synthetic_study, m, synthetic, Options(effects=["warp_drive"]))
    assert err.value.field == "effects" and "warp_drive" in err.value.message
    with pytest.raises(InputError) as err:
        investigate(synthetic_study, m, synthetic, Options(holdout=8))
    assert err.value.field == "holdout"


def test_a_switch_an_existing_parameter_explains_as_well_is_not_named(
        synthetic_study: Study) -> None:
    """A new effect whose signature re-calibrating bond_strength reproduces is absorbed."""
    sim = dict(synthetic_study.simulation or {})
    effects = dict(sim["effects"])  # type: ignore[call-overload]
    effects["mimic"] = {"signature": {"chopping_rate": {"Intercept": 3.0, "A": 1.0},
                                      "throwing_cv": {"Intercept": -0.2}}}
    sim["effects"] = effects
    study = synthetic_study.model_copy(update={"simulation": sim})
    backend = SyntheticBackend.from_study(study)
    doc = hide(study, backend, {"mimic": 0.5}, seed=2)
    assert doc["significant"]
    assert doc["verdict"] != "named" or doc["effect"] != "mimic"
    mimic = next(c for c in doc["candidates"] if c["name"] == "mimic")
    assert mimic["absorbed_by_existing"] is True
    assert "bond_strength" in doc["ambiguous_between"]
    nothing = [c for c in doc["candidates"] if c["kind"] == "switch" and
               c["delta_bic_vs_none"] >= 0]
    assert nothing and not any(c["absorbed_by_existing"] for c in nothing)
