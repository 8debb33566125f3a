"""Externally studentised residuals where they are undefined: null in the JSON, never a
rounding residue (a saturated fit's residuals are about 1e-14; a ratio of two roundings
reads as a studentised residual of 1e8 or 0). The defined ones are statsmodels' own."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import statsmodels.api as sm
from statsmodels.stats.outliers_influence import OLSInfluence

from solver.data.results import ResultsTable
from solver.rsm import ResponseAnalysis, analyze_response
from solver.study import study_from_mapping

STUDY = study_from_mapping({
    "name": "one factor",
    "factors": [{"name": "rotor_speed", "low": 1800, "high": 2200, "unit": "rpm"}],
    "design": {"type": "full_factorial", "levels": 2, "center_points": 0, "seed": 5},
    "responses": [{"name": "y", "unit": "%", "goal": "maximize"}],
    "model": {"order": "linear"},
})


def _fit(coded: list[float], y: list[float]) -> tuple[ResponseAnalysis, OLSInfluence]:
    """The linear fit of ``y`` on one coded factor, by the solver and by statsmodels."""
    x = np.asarray(coded, dtype=float)
    table = ResultsTable(run_ids=[str(i + 1) for i in range(len(x))],
                         actual=(2000.0 + 200.0 * x)[:, None], coded=x[:, None],
                         responses={"y": np.asarray(y, dtype=float)})
    ols = sm.OLS(np.asarray(y, dtype=float), sm.add_constant(x)).fit()
    return analyze_response(STUDY, table, "y"), OLSInfluence(ols)


def _json_external(a: ResponseAnalysis) -> list[float | None]:
    return [r["studentized_external"] for r in a.to_dict()["diagnostics"]]


def test_saturated_fit_has_no_studentised_residual() -> None:
    """Two runs, two coefficients (the smoke LIGGGHTS study): no residual df at all."""
    a, _ = _fit([-1.0, 1.0], [88.2, 91.7])
    assert all(abs(r.residual) < 1e-12 for r in a.diagnostics.runs)  # rounding, not zero
    assert _json_external(a) == [None, None]
    assert [r["studentized_internal"] for r in a.to_dict()["diagnostics"]] == [None, None]
    assert all("leverage_one" in r.flags and "outlier" not in r.flags for r in a.diagnostics.runs)


def test_no_df_left_without_a_run() -> None:
    """Three runs for two coefficients: the internal ones exist, the external ones (n - p - 1
    = 0 df for the deleted variance) do not."""
    a, infl = _fit([-1.0, 0.0, 1.0], [3.1, 4.2, 4.7])
    assert not any("leverage_one" in r.flags for r in a.diagnostics.runs)
    assert _json_external(a) == [None, None, None]
    np.testing.assert_allclose([r.studentized_internal for r in a.diagnostics.runs],
                               infl.resid_studentized_internal, rtol=1e-10)


def test_a_run_that_holds_all_the_residual() -> None:
    """Runs 1-3 lie on a line and run 4 does not: without run 4 the fit is exact, so its
    externally studentised residual is infinite. It is null and the run an outlier; the
    others are defined and agree with statsmodels (which gives run 4 about 3e15)."""
    a, infl = _fit([-1.0, -1 / 3, 1 / 3, 1.0], [1.0, 2.0, 3.0, 9.0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        reference = infl.resid_studentized_external
    ext = _json_external(a)
    assert ext[3] is None
    assert "outlier" in a.diagnostics.runs[3].flags
    np.testing.assert_allclose(np.asarray(ext[:3], dtype=float), reference[:3], rtol=1e-8)
    assert not any("outlier" in r.flags for r in a.diagnostics.runs[:3])
    # the measures on the deleted variance are undefined with it
    row = a.to_dict()["diagnostics"][3]
    assert row["dffits"] is None and all(v is None for v in row["dfbetas"].values())
    # the internal one is defined: run 4 carries all the residual SS, r^2 = n - p
    assert a.diagnostics.runs[3].studentized_internal ** 2 == pytest.approx(2.0, rel=1e-9)
