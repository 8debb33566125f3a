"""Step 5, the gap: measured minus simulated on the held-out settings, before and after.

Per response the RMSE of the residuals with its standard error (delta method: each
residual is e_i +- sd_i, so var(e_i^2) = 4 e_i^2 sd_i^2 + 2 sd_i^4), the RMSE that noise
alone would give (the floor no model can go below), and each point with its uncertainty.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from scipy import optimize, stats

from solver.discrepancy.measured import Measured
from solver.discrepancy.residuals import ResponseResiduals


def gap(measured: Measured, res: Mapping[str, ResponseResiduals]) -> dict[str, Any]:
    """response -> {rmse, rmse_se, noise_floor, points}."""
    out: dict[str, Any] = {}
    for name, r in res.items():
        e2 = r.residual ** 2
        rmse = math.sqrt(float(np.mean(e2)))
        var_mean = float(np.sum(4.0 * e2 * r.variance + 2.0 * r.variance ** 2)) / r.n ** 2
        out[name] = {
            "rmse": rmse,
            "rmse_se": math.sqrt(var_mean) / (2.0 * rmse) if rmse > 0 else math.sqrt(
                math.sqrt(var_mean)),
            "noise_floor": math.sqrt(float(np.mean(r.variance))),
            "points": [{"settings": measured.setting(int(g)), "trials": int(r.n_trials[i]),
                        "measured": float(r.measured[i]), "simulated": float(r.simulated[i]),
                        "residual": float(r.residual[i]), "se": math.sqrt(float(r.variance[i]))}
                       for i, g in enumerate(r.groups)],
        }
    return out


def rmse_ratio(before: Mapping[str, Any], after: Mapping[str, Any]) -> dict[str, float]:
    """RMSE after / before per response (the shrink)."""
    return {n: after[n]["rmse"] / before[n]["rmse"] for n in after
            if before.get(n) and before[n]["rmse"] > 0}


def standardised(g: Mapping[str, Any]) -> dict[str, float]:
    """The whole gap in units of noise, all responses together: ``rms`` of every point's
    residual over its standard error (about 1 when only noise is left) and ``excess``, the
    systematic part, sqrt(max(0, mean z^2 - 1)): mean z^2 estimates 1 + (bias/se)^2, so
    this is what a model can remove, the noise being beyond any model. ``chi2`` (sum z^2)
    and ``n`` (points) are what :func:`shrink_interval` needs."""
    z = [p["residual"] / p["se"] for r in g.values() for p in r["points"] if p["se"] > 0]
    if not z:
        return {"rms": math.nan, "excess": math.nan, "chi2": math.nan, "n": 0}
    chi2 = float(np.sum(np.square(z)))
    mz2 = chi2 / len(z)
    return {"rms": math.sqrt(mz2), "excess": math.sqrt(max(0.0, mz2 - 1.0)), "chi2": chi2,
            "n": len(z)}


def excess_bounds(chi2: float, n: int, tail: float) -> tuple[float, float | None]:
    """One-sided bounds, each at confidence 1 - ``tail``, on the systematic gap
    sqrt(lambda / n), from sum z^2 ~ noncentral chi2(n, lambda) with lambda =
    sum (bias / se)^2. The low bound is 0 when the gap is not beyond noise at that level;
    the high bound is None (unbounded) only when there are no points.

    Approximate: the se hold an estimated seed scatter, so z is a little heavier-tailed
    than normal and the interval a little too narrow."""
    if n <= 0 or not math.isfinite(chi2):
        return 0.0, None

    def cdf(lam: float) -> float:
        return float(stats.chi2.cdf(chi2, n) if lam <= 0 else stats.ncx2.cdf(chi2, n, lam))

    def solve(target: float) -> float:  # the lambda at which cdf = target (cdf falls in lam)
        if cdf(0.0) <= target:
            return 0.0
        hi = max(1.0, chi2)
        while cdf(hi) > target:
            hi *= 2.0
        return float(optimize.brentq(lambda lam: cdf(lam) - target, 0.0, hi, xtol=1e-10))

    return math.sqrt(solve(1.0 - tail) / n), math.sqrt(solve(tail) / n)


def shrink_interval(before: Mapping[str, float], after: Mapping[str, float],
                    level: float = 0.95) -> dict[str, Any]:
    """The shrink (systematic gap after / before) with an interval that holds with at least
    ``level`` whatever the correlation of before and after (they share the measured
    values): each end from one-sided bounds at (1 - level) / 2 each (Bonferroni), low =
    after's low / before's high, high = after's high / before's low. ``high`` is None when
    the gap before is not shown to exceed noise at that level: there is then no systematic
    gap to shrink, and no shrink can be judged on these settings.

    Why: with a held-out setting or four, the systematic part of each gap is itself
    uncertain by about one noise unit, so a point estimate of the ratio compares noise with
    noise where the gap before is small (docs/discrepancy.md)."""
    tail = (1.0 - level) / 2.0
    b_lo, b_hi = excess_bounds(before["chi2"], int(before["n"]), tail)
    a_lo, a_hi = excess_bounds(after["chi2"], int(after["n"]), tail)
    low = a_lo / b_hi if b_hi else 0.0  # (gap before bounded to 0: nothing to judge)
    high = a_hi / b_lo if (a_hi is not None and b_lo > 0) else None
    return {"level": level, "low": low, "high": high}
