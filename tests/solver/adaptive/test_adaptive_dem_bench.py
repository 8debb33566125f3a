"""bench.adaptive_dem's own logic, on the surrogate backend (seconds, no LIGGGHTS): the
adaptive arm runs exactly what the loop decides, the limits are the Box-Behnken's observed
range, the confirmation's D is the study's desirability of the measured responses, a
second invocation resumes from the cache, and a capped one stops with partial results."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from bench import adaptive_dem as ad
from solver.adaptive import Observation, decide
from solver.design import build_design
from solver.design.coding import to_coded

BUDGET = 11  # the 8-run initial design and three picks: the loop's logic, quickly


def _quiet(_: str) -> None:
    pass


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("adaptive_dem")


@pytest.fixture(scope="module")
def result(work: Path) -> dict[str, Any]:
    return ad.bench(work, seeds=2, budget=BUDGET, jobs=2, backend="surrogate", log=_quiet)


def _coded(study: Any, settings: dict[str, float]) -> np.ndarray:
    return to_coded(np.array([settings[f.name] for f in study.factors]), study.factors)


def test_the_adaptive_arm_runs_exactly_the_loops_decisions(result: dict[str, Any]) -> None:
    assert result["partial"] is False
    limits = {k: tuple(v) for k, v in result["limits"].items()}
    study = ad.with_design(ad.base_document("surrogate"), ad.adaptive_design(BUDGET, 1),
                           limits)
    runs, trace = result["adaptive"]["runs"], result["adaptive"]["trace"]
    initial = build_design(study)
    assert len(runs) <= BUDGET
    assert [r["seed"] for r in runs] == list(range(1, len(runs) + 1))
    for r, row in zip(runs[: initial.n_runs], initial.coded, strict=True):
        assert r["batch"] == 0
        np.testing.assert_allclose(_coded(study, r["settings"]), row, atol=1e-9)
    assert [t["runs"] for t in trace] == list(range(initial.n_runs, len(runs) + 1))
    names = [r.name for r in study.responses]
    for t in trace:  # replay each decision, without the bench's cache, on the runs before it
        n = t["runs"]
        obs = [Observation(tuple(_coded(study, r["settings"])),
                           {k: r["responses"][k] for k in names}, r["batch"])
               for r in runs[:n]]
        dec = decide(study, obs, spent=n, free=1)
        assert dec.action == t["action"]
        np.testing.assert_allclose(dec.optimum.coded if dec.optimum else [],
                                   t["optimum"]["factors_coded"], atol=1e-9)
        if dec.action == "run":
            made = np.array([_coded(study, r["settings"]) for r in runs[n:n + len(dec.points)]])
            np.testing.assert_allclose(made, dec.points, atol=1e-9)
    assert trace[-1]["action"] == "stop"
    assert result["adaptive"]["stopped"] == trace[-1]["reason"] in ("stable", "budget")


def test_limits_are_the_bbds_range_and_the_confirmation_d_is_the_studys(
        result: dict[str, Any]) -> None:
    bbd = result["bbd"]["runs"]
    assert len(bbd) == 17
    for name, (lo, hi) in result["limits"].items():
        vals = [r["responses"][name] for r in bbd]
        assert (lo, hi) == (min(vals), max(vals))
    conf = result["confirmation"]
    (c_lo, c_hi), (p_lo, p_hi) = result["limits"]["chopping_rate"], result["limits"]["power_mean"]
    for way in ("bbd", "adaptive"):
        at = conf["at"][way]
        assert at["seeds"] == [101, 102]  # the same seeds at both points
        expected = []
        for seed in at["seeds"]:
            y = next(r for r in result["confirm_runs"]
                     if r["seed"] == seed and r["settings"] == conf["points"][way])["responses"]
            # Derringer-Suich by hand: maximise, minimise, equal importances
            d1 = min(max((y["chopping_rate"] - c_lo) / (c_hi - c_lo), 0.0), 1.0)
            d2 = min(max((p_hi - y["power_mean"]) / (p_hi - p_lo), 0.0), 1.0)
            expected.append(math.sqrt(d1 * d2))
        assert at["d"] == pytest.approx(expected, abs=1e-12)
        assert at["d_mean"] == pytest.approx(sum(expected) / 2)
        assert at["d_se"] == pytest.approx(abs(expected[0] - expected[1]) / 2)
    assert conf["points"]["bbd"] == result["bbd"]["optimum"]["factors"]
    assert conf["points"]["adaptive"] == result["adaptive"]["optimum"]["factors"]
    paired = conf["paired"]
    assert paired["d_diff"] == pytest.approx(
        [a - b for a, b in zip(conf["at"]["bbd"]["d"], conf["at"]["adaptive"]["d"],
                               strict=True)])


def test_a_second_invocation_resumes_from_the_cache(work: Path,
                                                    result: dict[str, Any]) -> None:
    again = ad.bench(work, seeds=2, budget=BUDGET, jobs=1, backend="surrogate", log=_quiet)
    assert again["simulations_run"] == 0
    assert again["simulations_asked"] == result["simulations_asked"]
    assert again["adaptive"]["trace"] == result["adaptive"]["trace"]
    assert again["confirmation"] == result["confirmation"]


def test_the_runs_cap_stops_with_partial_results(tmp_path: Path) -> None:
    doc = ad.bench(tmp_path, seeds=2, budget=BUDGET, jobs=1, backend="surrogate", cap=5,
                   log=_quiet)
    assert doc["partial"] is True and "runs-cap 5" in doc["stopped_by"]
    assert doc["simulations_asked"] == 5 and "bbd" not in doc
    assert len(list((tmp_path / "runs").glob(f"*/{ad.RUN_FILE}"))) == 5
