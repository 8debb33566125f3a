"""Acquisition functions over the GP posteriors, by Monte Carlo.

Expected improvement of the overall desirability D: D is a non-linear (geometric-mean,
clipped-ramp) function of several responses, so its posterior has no closed form; draws of
each response's posterior mean at a candidate, pushed through the study's own desirability
functions, give D's distribution and E[max(D - D_best, 0)]. The same standard-normal draws
serve every candidate (common random numbers), so two candidates are compared on the same
luck and the argmax does not jitter with the sampling.

Expected hypervolume improvement: the objectives are the individual desirabilities
d_i in [0, 1] (all to be maximised, reference point 0), the current front the
non-dominated d-vectors of the posterior means at the runs made; each draw's improvement of
the dominated hypervolume is averaged. Exact for two objectives, pymoo's indicator above.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from solver.adaptive.posterior import Posterior
from solver.optimize.models import ResponseModels


def posterior_draws(gps: Sequence[Posterior], x: NDArray[np.float64],
                    z: NDArray[np.float64]) -> NDArray[np.float64]:
    """(samples, n, responses): mean + sd * z, with ``z`` (samples, responses) shared."""
    out = np.empty((z.shape[0], x.shape[0], len(gps)))
    for j, gp in enumerate(gps):
        mean, sd = gp.mean_sd(x)
        out[:, :, j] = mean[None, :] + sd[None, :] * z[:, j, None]
    return out


def expected_improvement_d(models: ResponseModels, gps: Sequence[Posterior],
                           x: NDArray[np.float64], best: float, z: NDArray[np.float64]
                           ) -> NDArray[np.float64]:
    draws = posterior_draws(gps, x, z)
    s, n, r = draws.shape
    big_d = models.overall_d(draws.reshape(s * n, r)).reshape(s, n)
    return np.asarray(np.mean(np.maximum(big_d - best, 0.0), axis=0), dtype=float)


def pareto_front(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Non-dominated rows (maximisation)."""
    p = np.asarray(points, dtype=float)
    keep = np.ones(len(p), dtype=bool)
    for i in range(len(p)):
        if keep[i]:
            dominated = np.all(p <= p[i], axis=1) & np.any(p < p[i], axis=1)
            keep &= ~dominated
    return p[keep]


def hypervolume(front: NDArray[np.float64]) -> float:
    """Volume dominated by ``front`` above the origin (maximisation)."""
    f = np.asarray(front, dtype=float)
    f = f[np.all(f > 0, axis=1)] if f.size else f
    if f.size == 0:
        return 0.0
    if f.shape[1] == 2:
        f = f[np.argsort(-f[:, 0])]
        hv, top = 0.0, 0.0
        for a, b in f:
            if b > top:
                hv += a * (b - top)
                top = b
        return float(hv)
    from pymoo.indicators.hv import HV

    return float(HV(ref_point=np.zeros(f.shape[1]))(-f))


def expected_hypervolume_improvement(
    models: ResponseModels, gps: Sequence[Posterior], x: NDArray[np.float64],
    front: NDArray[np.float64], z: NDArray[np.float64],
) -> NDArray[np.float64]:
    draws = posterior_draws(gps, x, z)
    s, n, r = draws.shape
    act = models.active
    d = models.individual_d(draws.reshape(s * n, r))[:, act].reshape(s, n, len(act))
    base = hypervolume(front)
    out = np.zeros(n)
    for i in range(n):
        total = 0.0
        for k in range(s):
            point = d[k, i]
            if front.size and np.any(np.all(front >= point, axis=1)):
                continue  # dominated: no improvement
            total += hypervolume(np.vstack([front, point[None, :]])) - base
        out[i] = total / s
    return out
