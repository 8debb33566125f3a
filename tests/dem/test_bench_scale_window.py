"""bench.scale's window mode: a deck's first steps timed by LIGGGHTS, counted as the cost
model counts a whole run's particle-steps, and kept out of the whole-run wall checks."""

from __future__ import annotations

from pathlib import Path

import pytest

from bench.scale import _spec, fit, prediction_checks, window_run
from solver.dem.model.prepare import prepare_run


def test_a_window_counts_every_resident_sphere_and_is_fitted_like_a_run(
        binary: Path, tmp_path: Path) -> None:
    spec = _spec("smoke", seed=2, ranks=1, simulated_time_s=None)
    steps = 400
    row = window_run(spec, tmp_path / "w", steps)

    # the parked feed holds every stem's spheres from step 0: the window's particle-steps
    # are its steps times the whole feed's spheres, as the cost model counts a whole run
    prep = prepare_run(spec, tmp_path / "count")
    spheres = prep.feed.straw_count * prep.plan.chain.sphere_count
    assert row["window_steps"] == steps
    assert row["particle_steps"] == pytest.approx(steps * spheres, rel=0.02)
    assert 0 < row["liggghts_s"] < row["wall_s"]
    assert row["breakdown_s"]["modify"] > 0  # the window times its fixes (modify_timing on)
    assert row["particle_steps_per_s"] == pytest.approx(row["particle_steps"] / row["liggghts_s"])

    model = fit([row], source="test")
    assert model.rates["smoke"] == pytest.approx(row["particle_steps_per_s"])
    assert prediction_checks([row], model) == []  # a window says nothing of a whole run's wall
