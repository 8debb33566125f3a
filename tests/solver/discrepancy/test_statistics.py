"""The numbers: test tails against published tables, the trend against statsmodels' WLS,
the exact strength fit against a brute-force search, the gap's RMSE uncertainty against a
Monte Carlo."""

from __future__ import annotations

import math

import numpy as np
import pytest
import statsmodels.api as sm

from solver.design.coding import to_coded
from solver.discrepancy.detect import trend
from solver.discrepancy.gap import gap
from solver.discrepancy.measured import measured_from_text
from solver.discrepancy.noise import Noise, residual_variance
from solver.discrepancy.residuals import response_residuals
from solver.discrepancy.signature import Signature, fit_strength
from solver.discrepancy.significance import misfit_p
from solver.study import Study


def test_misfit_tails_match_published_tables() -> None:
    # chi-square 0.95 quantile, 10 df: 18.307; F(5, 10) 0.95 quantile: 3.326 (e.g. NIST
    # e-Handbook tables 1.3.6.7.4 and 1.3.6.7.2)
    assert misfit_p(18.307, 10, math.inf) == pytest.approx(0.05, abs=2e-4)
    assert misfit_p(5 * 3.326, 5, 10) == pytest.approx(0.05, abs=2e-4)
    assert misfit_p(0.0, 0, 4) == 1.0


def test_satterthwaite_degrees_of_freedom() -> None:
    m, s = Noise(1.0, 4.0, "replicates"), Noise(0.5, 6.0, "seeds")
    var, df = residual_variance(m, np.array([2, 2]), s, 3)
    a, b = 1.0 / 2, 0.25 / 3
    assert var.tolist() == pytest.approx([a + b, a + b])
    assert df == pytest.approx((2 * (a + b)) ** 2 / ((2 * a) ** 2 / 4 + (2 * b) ** 2 / 6))
    _, df_known = residual_variance(Noise(1.0, math.inf, "stated"), np.array([1]),
                                    Noise(0.0, math.inf, "none"), 1)
    assert math.isinf(df_known)


def test_trend_equals_weighted_least_squares(reference_study: Study) -> None:
    rng = np.random.default_rng(5)
    rows = ["rotor_speed,forward_speed,clearance,chopping_rate"]
    x = np.column_stack([rng.uniform(1800, 2200, 12), rng.uniform(0.8, 1.2, 12),
                         rng.uniform(8, 12, 12)])
    y = 90 + 8.0 * (x[:, 1] - 1.0) + rng.normal(0, 0.3, 12)
    rows += [f"{a},{b},{c},{v}" for (a, b, c), v in zip(x, y, strict=True)]
    m = measured_from_text("\n".join(rows) + "\n", reference_study)
    sim = {"chopping_rate": np.full((12, 1), 90.0)}
    noise = {"chopping_rate": Noise(0.3, math.inf, "stated")}
    r = response_residuals(m, sim, noise)["chopping_rate"]
    t = trend(reference_study, m, r)
    assert t is not None and t["steepest"] == "forward_speed"
    coded = to_coded(m.settings[r.groups], reference_study.factors)
    fit = sm.WLS(r.residual, sm.add_constant(coded), weights=1.0 / r.variance).fit()
    # statsmodels scales the covariance by the residual variance; ours takes it as known
    cov = fit.normalized_cov_params
    for j, f in enumerate(reference_study.factors, start=1):
        assert t["slopes"][f.name]["slope"] == pytest.approx(fit.params[j] / f.half_range)
        assert t["slopes"][f.name]["se"] == pytest.approx(math.sqrt(cov[j, j]) / f.half_range)
    assert t["slopes"]["forward_speed"]["slope"] == pytest.approx(8.0, abs=1.5)
    assert t["slopes"]["forward_speed"]["p"] < 1e-6
    assert "grows with forward_speed" in t["text"]


def test_strength_fit_is_the_brute_force_minimum() -> None:
    rng = np.random.default_rng(2)
    d1, d2 = rng.normal(size=8), rng.normal(size=8)
    sig = Signature.from_runs([0.5, 1.0], [d1, 1.8 * d2])  # non-linear in strength
    var = rng.uniform(0.5, 2.0, 8)
    for e in (0.7 * d1, sig.at(0.8) + rng.normal(0, 0.1, 8), -0.3 * d1, rng.normal(size=8)):
        s, chi2 = fit_strength(sig, e, var, -0.5, 1.5)
        grid = np.linspace(-0.5, 1.5, 5001)
        brute = [float(np.sum((e - sig.at(g)) ** 2 / var)) for g in grid]
        assert chi2 <= min(brute) + 1e-12  # exact: never above any grid point
        assert chi2 == pytest.approx(min(brute), rel=1e-4, abs=1e-9)
        assert s == pytest.approx(grid[int(np.argmin(brute))], abs=5e-4)


def test_rmse_uncertainty_matches_monte_carlo(reference_study: Study) -> None:
    rows = ["rotor_speed,forward_speed,clearance,chopping_rate"]
    rows += [f"{a},1.0,10,{v}" for a, v in zip(range(1800, 2201, 50), range(91, 100),
                                                 strict=True)]
    m = measured_from_text("\n".join(rows) + "\n", reference_study)
    true_e = np.linspace(-1.0, 2.0, m.n_settings)
    sd = 0.4
    noise = {"chopping_rate": Noise(sd, math.inf, "stated")}
    rng = np.random.default_rng(9)
    sims = []
    for _ in range(2000):
        sim = m.means("chopping_rate") - true_e - rng.normal(0, sd, m.n_settings)
        sims.append(gap(m, response_residuals(m, {"chopping_rate": sim[:, None]}, noise))[
            "chopping_rate"]["rmse"])
    one = gap(m, response_residuals(
        m, {"chopping_rate": (m.means("chopping_rate") - true_e)[:, None]}, noise))
    assert one["chopping_rate"]["rmse_se"] == pytest.approx(float(np.std(sims)), rel=0.15)
    assert len(one["chopping_rate"]["points"]) == m.n_settings
