"""Each run of a LIGGGHTS study gets a seed of its own, from the study's seed and the run's
name: replicated points scatter as real trials do (one seed for all made a design's centre
points one run repeated, with no pure error), a retried run keeps its seed."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from solver.backends import get_backend
from solver.backends.base import run_identity, run_name
from solver.backends.liggghts import run_seed
from solver.study import study_from_mapping
from store.rundirs import attempt_dir, run_dir

STUDY = {
    "name": "seeds",
    "factors": [{"name": "rotor_speed", "low": 1800, "high": 2200, "unit": "rpm"},
                {"name": "forward_speed", "low": 0.8, "high": 1.2, "unit": "m/s"}],
    "design": {"type": "full_factorial", "levels": 2, "center_points": 2, "seed": 5},
    "responses": [{"name": "chopping_rate", "unit": "%", "goal": "maximize"},
                  {"name": "power_mean", "unit": "W", "goal": "minimize"}],
    "model": {"order": "linear"},
    "simulation": {"fidelity": "smoke",
                   "responses": {"chopping_rate": "chopping_rate_pct",
                                 "power_mean": "power_mean_w"},
                   "run": {"clearance_cm": 10, "seed": 7}},
}


def test_run_seed_depends_on_the_study_seed_and_the_run_name_only(tmp_path: Path) -> None:
    plain = run_seed(7, run_name(3))
    # the service's run directory, its retry's, and a test's one-directory layout name it alike
    for d in (run_dir(tmp_path, 12, 3), attempt_dir(tmp_path, 12, 3, 2), tmp_path / "run-0003"):
        assert run_seed(7, run_identity(d)[0]) == plain
    seeds = {run_seed(7, run_name(n)) for n in range(1, 201)}
    assert len(seeds) == 200  # no two runs of a study share a seed here
    assert run_seed(8, run_name(3)) != plain
    assert all(0 <= s <= 2**31 - 1 for s in seeds)


@pytest.mark.liggghts
def test_replicated_centre_points_are_independent_runs(binary: Path, tmp_path: Path) -> None:
    backend = get_backend(study_from_mapping(STUDY))
    centre = {"rotor_speed": 2000.0, "forward_speed": 1.0}
    first = backend.run(centre, tmp_path / "run-0005")
    second = backend.run(centre, tmp_path / "run-0006")
    retried = backend.run(centre, tmp_path / "service" / "run-0005" / "attempt-2")

    def seed_of(d: Path) -> int:
        return int(json.loads((d / "result.json").read_text())["spec"]["seed"])

    assert seed_of(tmp_path / "run-0005") == run_seed(7, "run-0005")
    assert seed_of(tmp_path / "run-0005") != seed_of(tmp_path / "run-0006")
    # a deterministic DEM run: a seed of its own is a different trial, the same seed the same
    assert first != second
    assert retried == first
