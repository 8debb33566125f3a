"""Interval factors: confidence, prediction (mean of m future runs) and tolerance.

At a point with ``d^2 = x0'(X'X)^-1 x0`` and residual variance s^2 on df degrees of freedom:

* confidence interval of the mean response: ``yhat +- t * s * sqrt(d^2)``;
* prediction interval of the mean of m future runs: ``yhat +- t * s * sqrt(1/m + d^2)``
  (Stat-Ease's confirmation interval);
* tolerance interval holding a proportion P of future runs with the stated confidence:
  ``yhat +- k * s``, with the exact two-sided factor for a normal linear model at that point
  (Odeh & Owen; Witkovsky 2014, AJS 43): k solves
  ``E_Z[ P(chi2_df > df * R^2(Z) / k^2) ] = confidence`` with ``Z ~ N(0, d^2)`` and R(z) the
  half-width with ``Phi(z + R) - Phi(z - R) = P``, i.e. ``R^2 = ncx2.ppf(P, 1, z^2)``. The
  expectation is a Gauss-Hermite quadrature; k is found by Brent's method. For the mean-only
  model (d^2 = 1/n) this is the classical exact normal tolerance factor.
"""

from __future__ import annotations

import math

import numpy as np

from solver.rsm.distributions import t_ppf

_NODES, _WEIGHTS = np.polynomial.hermite_e.hermegauss(64)  # for E[f(Z)], Z ~ N(0, 1)
_WEIGHTS = _WEIGHTS / _WEIGHTS.sum()


def t_quantile(confidence: float, df: int) -> float:
    return t_ppf(0.5 + confidence / 2.0, df) if df > 0 else math.nan


def tolerance_factor(d2: float, df: int, proportion: float, confidence: float) -> float:
    """Exact two-sided tolerance factor k (see the module docstring)."""
    if df <= 0 or not 0 < proportion < 1 or not 0 < confidence < 1 or d2 < 0:
        return math.nan
    from scipy import optimize, stats  # local: only tolerance intervals need them (start-up)

    z = math.sqrt(d2) * _NODES
    nc = z * z
    r2 = np.where(nc < 1e-14, stats.chi2.ppf(proportion, 1),
                  stats.ncx2.ppf(proportion, 1, np.maximum(nc, 1e-14)))

    def coverage(k: float) -> float:
        return float(_WEIGHTS @ stats.chi2.sf(df * r2 / (k * k), df)) - confidence

    lo, hi = 1e-6, 10.0
    while coverage(hi) < 0:
        hi *= 4.0
        if hi > 1e8:
            return math.inf
    return float(optimize.brentq(coverage, lo, hi, xtol=1e-12, rtol=1e-12))


def howe_tolerance_factor(d2: float, df: int, proportion: float, confidence: float) -> float:
    """Howe's (1969) closed-form approximation, for comparison with the exact factor."""
    from scipy import stats  # local: start-up time

    z = float(stats.norm.ppf(0.5 + proportion / 2.0))
    chi = float(stats.chi2.ppf(1.0 - confidence, df))
    return math.sqrt(df * (1.0 + d2) * z * z / chi)
