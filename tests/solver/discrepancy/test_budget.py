"""The batches an investigation may queue, counted from the request before any run: every
batch the replay really asks for fits the count of its step, for named, null and tied
verdicts, and the certain ones (the baseline) are exact."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from solver.backends.synthetic import SyntheticBackend
from solver.discrepancy import Options, investigate, measured_from_text
from solver.discrepancy.budget import batches, largest
from solver.discrepancy.hidden import random_settings, trials_csv
from solver.discrepancy.replay import Pending, Point, Replay
from solver.discrepancy.workflow import plan
from solver.study import Study
from tests.solver.discrepancy.conftest import NOISE


def _asked(study: Study, sim: SyntheticBackend, measured: Any, options: Options
           ) -> tuple[dict[str, Any], list[int]]:
    """Replay to the end as the service does; the size of every batch it queued."""
    done: dict[Point, dict[str, float]] = {}
    sizes: list[int] = []
    while True:
        try:
            return investigate(study, measured, Replay(sim, done), options), sizes
        except Pending as pending:
            sizes.append(len(pending.points))
            for p in pending.points:
                runs = sim.simulate(np.array([p.settings]), dict(p.effects), [p.seed])
                done[p] = {r: float(v[0, 0]) for r, v in runs.items()}


def _check(study: Study, sim: SyntheticBackend, text: str, options: Options) -> str:
    measured = measured_from_text(text, study)
    found = batches(study, measured, plan(measured, sim, options), options)
    doc, sizes = _asked(study, sim, measured, options)
    assert sizes[0] == found[0].runs and found[0].step == "baseline" and found[0].certain
    assert max(sizes) <= largest(found).runs
    by_step = {b.step: b.runs for b in found}
    by_step["calibration"] = max(b.runs for b in found if b.step == "calibration")
    if doc["significant"]:
        assert sizes[1] == by_step["signatures"]  # every candidate's trials at once
    if doc["verdict"] == "named":
        calibration = sizes[2:-1] if doc["heldout"] else sizes[2:]
        assert calibration and all(n <= by_step["calibration"] for n in calibration)
        assert len(calibration) <= sum(b.step == "calibration" for b in found)
        if doc["heldout"]:  # the gap after: only the held-out settings are new
            assert sizes[-1] == by_step["gap_after"]
    if doc["verdict"] == "ambiguous":
        assert sizes[-1] <= by_step["discriminating"]
    assert len(sizes) <= len(found)
    return str(doc["verdict"])


@pytest.mark.parametrize("hidden,seed", [({"straw_ground": 0.8}, 11), ({}, 3),
                                         ({"air_drag": 0.15}, 5)])
def test_every_batch_fits_its_count(synthetic_study: Study, synthetic: SyntheticBackend,
                                    hidden: dict[str, float], seed: int) -> None:
    rng = np.random.default_rng(seed)
    text = trials_csv(synthetic_study, synthetic, random_settings(synthetic_study, 12, rng),
                      hidden, NOISE, 3, rng)
    for calibration in ("batched", "brent"):
        options = Options(effects=["straw_ground", "air_drag", "bond_strength"], seeds=2,
                          holdout=4, calibration=calibration)
        verdict = _check(synthetic_study, synthetic, text, options)
        assert verdict == ("named" if hidden else "none")


def test_a_tie_fits_the_discriminating_count(synthetic_study: Study, tmp_path: Path) -> None:
    sim = dict(synthetic_study.simulation or {})
    sim["effects"] = {
        "lean": {"signature": {"chopping_rate": {"A": 2.0}}},
        "tilt": {"signature": {"chopping_rate": {"A": 2.0, "C": 2.0}}}}
    study = synthetic_study.model_copy(update={"simulation": sim})
    backend = SyntheticBackend.from_study(study)
    rng = np.random.default_rng(0)
    x = random_settings(study, 10, rng)
    x[:, 2] = 10.0  # C never varies: the two cannot be told apart
    text = trials_csv(study, backend, x, {"lean": 1.0}, NOISE, 3, rng)
    assert _check(study, backend, text, Options(holdout=2)) == "ambiguous"


def test_the_counts_follow_the_request(synthetic_study: Study,
                                       synthetic: SyntheticBackend) -> None:
    rng = np.random.default_rng(2)
    text = trials_csv(synthetic_study, synthetic, random_settings(synthetic_study, 9, rng),
                      {}, NOISE, 2, rng)
    measured = measured_from_text(text, synthetic_study)

    def count(**kw: Any) -> dict[str, int]:
        options = Options(**kw)
        found = batches(synthetic_study, measured, plan(measured, synthetic, options),
                        options)
        return {b.step: b.runs for b in found}  # the last of a step's batches

    one = count(effects=["straw_ground"], seeds=1, holdout=3)
    assert one["baseline"] == 9 and one["signatures"] == 6 * 1 * 2  # two trial strengths
    assert one["gap_after"] == 3 and one["calibration"] == 6  # the vertex: one strength
    brent = count(effects=["straw_ground"], seeds=1, holdout=3, calibration="brent")
    assert brent["calibration"] == 6  # every step one strength
    three = count(effects=["straw_ground", "air_drag"], seeds=3, holdout=3)
    assert three["baseline"] == 27 and three["signatures"] == 6 * 3 * (2 + 2)
    assert three["discriminating"] == 27 * 3 * (1 + 2 + 1)  # grid x seeds x (1 + 2 + pair)
