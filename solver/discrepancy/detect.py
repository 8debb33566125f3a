"""Step 1, detect: is there a disagreement beyond noise, how big, and where?

Per response: the misfit test of the residuals (solver/discrepancy/significance.py), their
RMS and mean with its standard error, and the trend of the residual over the factors: a
weighted least-squares plane through the residuals (the rsm package's linear terms),
slopes in the response's unit per factor unit with standard errors and p values, so "the
shortfall grows with forward speed" is a statement with its uncertainty.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from scipy import stats

from solver.design.coding import to_coded
from solver.discrepancy.measured import Measured
from solver.discrepancy.residuals import ResponseResiduals
from solver.discrepancy.significance import misfit_p
from solver.rsm.terms import model_matrix, model_terms
from solver.study.schema import Study

ALPHA = 0.05
"""Familywise level of the disagreement test (Bonferroni over responses)."""


def detect(study: Study, measured: Measured, res: Mapping[str, ResponseResiduals]
           ) -> dict[str, dict[str, Any]]:
    """The ``detected`` block: response -> {p, magnitude, trend, ...}."""
    out: dict[str, dict[str, Any]] = {}
    for name, r in res.items():
        chi2 = float(np.sum(r.residual ** 2 / r.variance))
        se_mean = math.sqrt(float(np.sum(r.variance))) / r.n
        out[name] = {
            "p": misfit_p(chi2, r.n, r.df),
            "magnitude": math.sqrt(float(np.mean(r.residual ** 2))),
            "mean_residual": float(np.mean(r.residual)),
            "mean_residual_se": se_mean,
            "chi2": chi2,
            "n_settings": r.n,
            "noise_sd": r.measurement.sd,
            "noise_source": r.measurement.source,
            "seed_sd": r.seeds.sd,
            "trend": trend(study, measured, r),
        }
    return out


def significant(detected: Mapping[str, Mapping[str, Any]], alpha: float = ALPHA) -> bool:
    """Any response disagrees at the familywise level ``alpha``."""
    return any(d["p"] < alpha / len(detected) for d in detected.values())


def trend(study: Study, measured: Measured, r: ResponseResiduals) -> dict[str, Any] | None:
    """Weighted plane through the residuals over the factors that vary among the measured
    settings; None when there are too few settings for a slope with an uncertainty."""
    coded = to_coded(measured.settings[r.groups], study.factors)
    varying = [j for j in range(coded.shape[1]) if np.ptp(coded[:, j]) > 1e-9]
    if not varying or r.n < len(varying) + 2:
        return None
    x = model_matrix(coded[:, varying], model_terms(len(varying), "linear"))
    w = 1.0 / r.variance
    xtwx = x.T @ (x * w[:, None])
    if np.linalg.matrix_rank(xtwx) < x.shape[1]:
        return None
    cov = np.linalg.inv(xtwx)
    beta = cov @ (x.T @ (w * r.residual))
    dist = stats.norm if math.isinf(r.df) else stats.t(r.df)
    slopes: dict[str, dict[str, Any]] = {}
    for i, j in enumerate(varying, start=1):
        f = study.factors[j]
        se = math.sqrt(float(cov[i, i]))
        slopes[f.name] = {"slope": float(beta[i]) / f.half_range,
                          "se": se / f.half_range, "unit": f.unit,
                          "p": float(2.0 * dist.sf(abs(float(beta[i])) / se))}
    best = min(slopes, key=lambda n: slopes[n]["p"])
    s = slopes[best]
    sign = "grows" if s["slope"] > 0 else "falls"
    text = (f"measured minus simulated {r.response} {sign} with {best}: "
            f"{s['slope']:+.3g} +- {s['se']:.2g} per {s['unit'] or 'unit'} (p {s['p']:.2g})")
    if s["p"] >= ALPHA:
        text = f"no trend over the factors beyond noise (steepest: {text})"
    return {"slopes": slopes, "steepest": best, "text": text}
