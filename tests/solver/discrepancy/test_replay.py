"""The workflow replayed on stored simulations (how the service runs an investigation's
simulations as runs): batch by batch it reaches the document the in-process workflow
makes, each simulation asked for once, the independent ones together."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from solver.backends.liggghts import LiggghtsBackend
from solver.backends.synthetic import SyntheticBackend
from solver.discrepancy import Options, investigate, measured_from_text
from solver.discrepancy.hidden import random_settings, trials_csv
from solver.discrepancy.replay import Pending, Point, Replay
from solver.discrepancy.variant import DemVariant, SyntheticVariant, point_backend
from solver.errors import SimulationError
from solver.study import Study, study_from_mapping
from tests.solver.discrepancy.conftest import NOISE

OPTIONS = Options(effects=["straw_ground", "air_drag", "bond_strength"], seeds=2, holdout=4)


def _measured(study: Study, sim: SyntheticBackend, hidden: dict[str, float]) -> Any:
    rng = np.random.default_rng(11)
    text = trials_csv(study, sim, random_settings(study, 12, rng), hidden, NOISE, 3, rng)
    return measured_from_text(text, study)


def _replayed(study: Study, sim: SyntheticBackend, measured: Any, tmp_path: Path
              ) -> tuple[dict[str, Any], list[list[Point]]]:
    """Replay until done, each missing batch simulated as the service's runs are: by the
    variant backend, one point per run directory."""
    done: dict[Point, dict[str, float]] = {}
    batches: list[list[Point]] = []
    names = [f.name for f in study.factors]
    while True:
        try:
            return investigate(study, measured, Replay(sim, done), OPTIONS), batches
        except Pending as pending:
            batches.append(pending.points)
            for i, p in enumerate(pending.points):
                assert p not in done  # never asked for again
                backend = point_backend(study, p.variant())
                assert isinstance(backend, SyntheticVariant)
                point = dict(zip(names, p.settings, strict=True))
                done[p] = backend.run(point, tmp_path / f"b{len(batches)}-{i}")


@pytest.mark.parametrize("hidden", [{"straw_ground": 0.8}, {}])
def test_the_replay_reaches_the_in_process_document(
        synthetic_study: Study, synthetic: SyntheticBackend, tmp_path: Path,
        hidden: dict[str, float]) -> None:
    measured = _measured(synthetic_study, synthetic, hidden)
    direct = investigate(synthetic_study, measured, synthetic, OPTIONS)
    replayed, batches = _replayed(synthetic_study, synthetic, measured, tmp_path)
    # the same document; values to rounding (a point simulated alone rounds its
    # polynomial's last bit apart from one in a matrix of settings)
    for key in ("verdict", "effect", "reason", "heldout", "training", "simulations"):
        assert replayed[key] == direct[key], key
    assert [c["name"] for c in replayed["candidates"]] == [c["name"] for c in
                                                           direct["candidates"]]
    assert [c["score"] for c in replayed["candidates"]] == pytest.approx(
        [c["score"] for c in direct["candidates"]])
    assert replayed["calibrated"] == pytest.approx(direct["calibrated"], rel=1e-6)
    assert json.loads(json.dumps(replayed["detected"])).keys() == direct["detected"].keys()
    asked = sum(len(b) for b in batches)
    assert asked <= replayed["simulations"]  # repeats (e.g. after calibration) are reused
    n_train = len(replayed["training"])
    if hidden:
        assert replayed["effect"] == "straw_ground"
        # the baseline, then every candidate's signature at once (one batch)...
        assert len(batches[0]) == measured.n_settings * OPTIONS.seeds
        trials = sum(2 for _ in OPTIONS.effects or [])
        assert len(batches[1]) == trials * n_train * OPTIONS.seeds
        # ... then the calibration's steps one by one, then the gap after
        assert 3 <= len(batches) <= 3 + 8
    else:
        assert replayed["verdict"] == "none" and len(batches) == 1


def test_a_simulation_that_failed_for_good_fails_the_replay(
        synthetic_study: Study, synthetic: SyntheticBackend) -> None:
    measured = _measured(synthetic_study, synthetic, {"straw_ground": 0.8})
    with pytest.raises(Pending) as first:
        investigate(synthetic_study, measured, Replay(synthetic, {}), OPTIONS)
    lost = first.value.points[0]
    with pytest.raises(SimulationError, match="abandoned after 2 attempts") as err:
        investigate(synthetic_study, measured,
                    Replay(synthetic, {}, {lost: "abandoned after 2 attempts"}), OPTIONS)
    assert err.value.field == "simulation"


def test_a_variant_on_the_dem_model_is_the_effect_simulators_run(tmp_path: Path) -> None:
    from tests.dem.test_discrepancy_dem import DOC

    study = study_from_mapping(DOC)
    assert isinstance(point_backend(study, None), LiggghtsBackend)
    variant = point_backend(study, {"effects": {"blade_wear": 12.0}, "seed": 3})
    assert isinstance(variant, DemVariant)
    assert variant.time_limit_s == LiggghtsBackend.from_study(study).time_limit_s
    point = {"rotor_speed": 2000.0, "forward_speed": 1.0, "clearance": 10.0}
    sim = variant.simulator(tmp_path)
    from solver.dem.model.spec import parse_spec

    spec = parse_spec(sim.spec_data(point, variant.effects, variant.seed))
    assert spec.seed == 3 and spec.physics.blade_wear.worn_length_mm == 12.0
