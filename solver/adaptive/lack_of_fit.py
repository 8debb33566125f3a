"""Is there structure left in the quadratic's residuals? A lack-of-fit test without
replicates.

The classical lack-of-fit test needs pure error from replicated settings, which an adaptive
study seldom has. What separates "the response is a bowl seen through noise" from "the
response is not a bowl" is then whether the residuals of the quadratic are correlated in
space: noise is independent from run to run, a missed shape is smooth. The test compares two
models of the runs, both with the quadratic as their mean, by restricted (REML) likelihood,
so the ten coefficients are paid for alike: independent noise only, and independent noise
plus a Matern 5/2 process (one length scale per factor, the GP's kernel and bounds). A
process with length scales far below the runs' spacing is indistinguishable from noise and
gains nothing, so a Gaussian process that "threads" the noise of a bowl passes the test as
noise, as it should.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy import linalg
from scipy.optimize import minimize

from solver.adaptive.gp import LENGTH_BOUNDS

RATIO_BOUNDS = (1e-4, 1e4)  # the process's variance over the noise's
STARTS = 4


def _matern52(sq_diff: NDArray[np.float64], length: NDArray[np.float64]
              ) -> NDArray[np.float64]:
    """The correlation matrix from the runs' squared differences per factor (k, n, n)."""
    d = np.sqrt(np.tensordot(1.0 / length**2, sq_diff, axes=1))
    s = math.sqrt(5.0) * d
    return np.asarray((1.0 + s + s**2 / 3.0) * np.exp(-s), dtype=float)


def _reml(r_mat: NDArray[np.float64], f: NDArray[np.float64], y: NDArray[np.float64]) -> float:
    """REML log likelihood (constants dropped) of y ~ N(F b, s^2 R), s^2 profiled out."""
    n, p = f.shape
    try:
        c = linalg.cho_factor(r_mat, lower=True)
    except linalg.LinAlgError:
        return -math.inf
    rf = linalg.cho_solve(c, f)
    ry = linalg.cho_solve(c, y)
    gram = f.T @ rf
    sign, logdet_gram = np.linalg.slogdet(gram)
    if sign <= 0:
        return -math.inf
    beta = np.linalg.solve(gram, f.T @ ry)
    quad = float(y @ ry - (f.T @ ry) @ beta)
    if quad <= 0:
        return -math.inf
    logdet_r = 2.0 * float(np.sum(np.log(np.diag(c[0]))))
    df = n - p
    return -0.5 * (df * math.log(quad / df) + logdet_r + logdet_gram + df)


def likelihood_ratio(x: NDArray[np.float64], f: NDArray[np.float64], y: NDArray[np.float64],
                     *, seed: int = 0) -> float:
    """Twice the REML log-likelihood gain of noise + Matern over noise alone, both on the
    mean ``f`` (the quadratic's model matrix); 0 when nothing is gained."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    y = np.asarray(y, dtype=float)
    n, k = x.shape
    null = _reml(np.eye(n), f, y)
    sq_diff = (x.T[:, :, None] - x.T[:, None, :]) ** 2
    if not math.isfinite(null):
        return 0.0
    lo = np.log([RATIO_BOUNDS[0]] + [LENGTH_BOUNDS[0]] * k)
    hi = np.log([RATIO_BOUNDS[1]] + [LENGTH_BOUNDS[1]] * k)

    def neg(theta: NDArray[np.float64]) -> float:
        ratio, length = math.exp(theta[0]), np.exp(theta[1:])
        v = _reml(ratio * _matern52(sq_diff, length) + np.eye(n), f, y)
        return -v if math.isfinite(v) else 1e300

    rng = np.random.default_rng(seed)
    starts = [np.log([1.0] + [0.8] * k)] + [rng.uniform(lo, hi) for _ in range(STARTS - 1)]
    best = null
    for t0 in starts:
        res = minimize(neg, t0, method="L-BFGS-B", bounds=list(zip(lo, hi, strict=True)))
        best = max(best, -float(res.fun))
    return max(0.0, 2.0 * (best - null))
