"""The desirability optimum lands on the kink of D, to 1e-9.

The reference study (examples/reference_study.yaml, Applied Sciences 16(4) 1934) with equal
importances: the best setting has the throwing CV exactly at its lower limit 8.71 % (where
its d reaches 1) and forward speed at its upper bound. The multi-start search alone stopped
short of that kink (D 0.98192046, 0.5 rpm off); the exact maximum (0.98192142...) is
computed here independently: along B = +1 the constraint CV = 8.71 gives C as a root of a
quadratic for each A, and the chopping rate is maximised along that curve by a bounded
scalar search.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from solver import pipeline
from solver.data import read_results
from solver.rsm.model import FittedModel
from solver.study import Study, load_study, study_from_mapping

CV_LIMIT = 8.71


def _equal_importance(path: Path) -> Study:
    doc = load_study(path).model_dump(mode="json")
    for r in doc["responses"]:
        r["importance"] = 3
    return study_from_mapping(doc)


def _c_on_the_limit(cv: FittedModel, a: float, c_near: float) -> float:
    """The C with CV(a, 1, C) = 8.71: CV is quadratic in C, so three values give it exactly."""
    pts = np.array([[a, 1.0, -1.0], [a, 1.0, 0.0], [a, 1.0, 1.0]])
    lo, mid, hi = cv.predict(pts)
    q2, q1, q0 = (hi + lo) / 2 - mid, (hi - lo) / 2, mid - CV_LIMIT
    roots = np.roots([q2, q1, q0]).real
    return float(roots[np.argmin(np.abs(roots - c_near))])


def test_reference_optimum_is_exact_at_the_kink(
    reference_study_path: Path, reference_results_path: Path
) -> None:
    study = _equal_importance(reference_study_path)
    table = read_results(reference_results_path, study)
    analysis = pipeline.analyze(study, table)
    opt = pipeline.optimize(study, table, analysis)["optimum"]
    chop, cv = analysis.models()
    z = opt["factors_coded"]
    assert z["forward_speed"] == pytest.approx(1.0, abs=1e-12)
    assert opt["predictions"]["throwing_cv"]["value"] == pytest.approx(CV_LIMIT, abs=1e-9)

    def minus_chop(a: float) -> float:
        c = _c_on_the_limit(cv, a, z["clearance"])
        return -float(chop.predict(np.array([[a, 1.0, c]]))[0])

    best = minimize_scalar(minus_chop, bounds=(z["rotor_speed"] - 0.05, z["rotor_speed"] + 0.05),
                           method="bounded", options={"xatol": 1e-12})
    low, high = 84.91, 98.93  # the study's limits for the chopping rate
    exact_d = float(np.sqrt((-best.fun - low) / (high - low)))  # d_cv = 1, equal importances
    assert exact_d == pytest.approx(0.98192142, abs=5e-9)
    assert opt["desirability"] == pytest.approx(exact_d, abs=1e-9)
    assert opt["desirability"] <= exact_d + 1e-12
    rpm = study.factors[0].center + best.x * study.factors[0].half_range
    assert opt["factors"]["rotor_speed"] == pytest.approx(rpm, abs=1e-3)
