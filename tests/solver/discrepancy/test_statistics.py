"""The numbers: test tails against published tables, the trend against statsmodels' WLS,
the exact strength fit against a brute-force search, the gap's RMSE uncertainty against a
Monte Carlo."""

from __future__ import annotations

import math

import numpy as np
import pytest
import statsmodels.api as sm
from scipy import stats

from solver.design.coding import to_coded
from solver.discrepancy.detect import trend
from solver.discrepancy.gap import excess_bounds, gap, shrink_interval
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


def test_systematic_gap_bounds_cover_at_their_level() -> None:
    """Each one-sided bound of excess_bounds misses the true systematic gap in about its
    tail's share of draws (Monte Carlo of sum z^2 with z ~ N(bias, 1)); with no gap the
    low bound is above 0 in the test's 5 %, and 0 on noise alone."""
    rng = np.random.default_rng(7)
    for n, lam in ((2, 0.0), (2, 6.0), (8, 20.0)):
        true = math.sqrt(lam / n)
        lo_miss = hi_miss = 0
        draws = 400
        for _ in range(draws):
            z = rng.normal(math.sqrt(lam / n), 1.0, n)
            lo, hi = excess_bounds(float(np.sum(z ** 2)), n, 0.05)
            assert hi is not None and 0.0 <= lo <= hi
            lo_miss += lo > true
            hi_miss += hi < true
        tol = 3 * math.sqrt(0.05 * 0.95 / draws)
        assert lo_miss / draws == pytest.approx(0.05, abs=tol)  # at 0: the 5 % test
        if lam > 0:  # (a true gap of 0 cannot be above the high bound)
            assert hi_miss / draws == pytest.approx(0.05, abs=tol)
    assert excess_bounds(1.0, 2, 0.025)[0] == 0.0  # chi2 1 on 2 points: only noise


def test_systematic_gap_bounds_match_closed_form_and_monte_carlo() -> None:
    """The bounds' noncentral chi2 against computations that do not use scipy's ncx2: on
    one point sum z^2 = (Z + mu)^2, whose cdf is Phi(sqrt(c) - mu) - Phi(-sqrt(c) - mu) in
    closed form; on eight, at each bound, the share of simulated sum (Z_i + mu)^2 above the
    observed chi2 is the bound's tail (1 - tail for the high bound)."""
    tail = 0.025
    for c in (9.0, 30.0):  # one point, 3 and 5.5 noise units
        lo, hi = excess_bounds(c, 1, tail)
        assert hi is not None

        r = math.sqrt(c)
        below = [float(stats.norm.cdf(r - mu) - stats.norm.cdf(-r - mu)) for mu in (lo, hi)]
        assert below == pytest.approx([1.0 - tail, tail], abs=1e-6)
    rng = np.random.default_rng(3)
    n, chi2, draws = 8, 40.0, 400_000
    lo, hi = excess_bounds(chi2, n, tail)
    assert hi is not None and 0.0 < lo < hi
    tol = 4 * math.sqrt(tail * (1 - tail) / draws)
    for mu, above in ((lo, tail), (hi, 1.0 - tail)):
        x = np.sum(np.square(rng.standard_normal((draws, n)) + mu), axis=1)
        assert float(np.mean(x > chi2)) == pytest.approx(above, abs=tol)


def test_shrink_interval_covers_the_true_shrink() -> None:
    """Before and after share the measured values (the residuals are measured minus each
    simulation), so they are correlated; the Bonferroni interval still covers the true
    ratio of systematic gaps in at least 95 % of draws. A gap before that noise explains
    leaves the high end unbounded: no shrink can be judged there."""
    rng = np.random.default_rng(11)
    n, bias_before, bias_after = 8, 3.0, 0.6  # true shrink 0.2
    covered, draws = 0, 300
    for _ in range(draws):
        noise = rng.normal(0.0, 1.0, n)  # the measured values' noise, in both gaps
        before = {"chi2": float(np.sum((bias_before + noise) ** 2)), "n": n}
        after = {"chi2": float(np.sum((bias_after + noise) ** 2)), "n": n}
        iv = shrink_interval(before, after)
        assert iv["level"] == 0.95 and iv["high"] is not None
        covered += iv["low"] <= bias_after / bias_before <= iv["high"]
    assert covered / draws >= 0.95
    flat = shrink_interval({"chi2": 2.0, "n": 2}, {"chi2": 0.5, "n": 2})
    assert flat["high"] is None and flat["low"] == 0.0
