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
    this is what a model can remove, the noise being beyond any model."""
    z = [p["residual"] / p["se"] for r in g.values() for p in r["points"] if p["se"] > 0]
    if not z:
        return {"rms": math.nan, "excess": math.nan}
    mz2 = float(np.mean(np.square(z)))
    return {"rms": math.sqrt(mz2), "excess": math.sqrt(max(0.0, mz2 - 1.0))}
