"""Multi-start maximisation of the overall desirability D inside the coded box.

Each start is polished by a local optimiser: L-BFGS-B when only the box bounds apply,
SLSQP when linear constraints do. The merit minimised is ``-D`` where D > 0 and the
importance-weighted distance past the d = 0 limits where D = 0. The two meet at 0 on the
boundary of the D > 0 region, so a start on the flat D = 0 plateau is pulled towards the
acceptable region instead of stopping where it began (plain ``-D`` has no slope there).

Gradients are central differences evaluated as one batch of 2k + 1 points, so a fitted model
is called once per gradient rather than 2k + 1 times. D has kinks (where a response crosses
a limit or a target), where these searches stop just short of the maximum; the best distinct
optima are therefore polished by :func:`solver.optimize.polish.polish` (a smooth
reformulation solved by SLSQP), which lands on the kink.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from solver.optimize.constraints import CodedConstraints, chebyshev_centre
from solver.optimize.models import ResponseModels
from solver.optimize.polish import polish
from solver.optimize.result import Solution
from solver.optimize.starts import Sampler, start_points

_STEP = 1e-6


@dataclass(frozen=True)
class SearchOutcome:
    solutions: list[Solution]  # best first
    warnings: list[str] = field(default_factory=list)
    evaluated_starts: int = 0


def merit(models: ResponseModels, z: NDArray[np.float64]) -> NDArray[np.float64]:
    """The quantity minimised, for each row of ``z``: ``-D`` or, where D = 0, the violation."""
    y = models.predict(z)
    big_d = models.overall_d(y)
    return np.where(big_d > 0.0, -big_d, models.violation(y))


def _fun_and_grad(
    models: ResponseModels, z: NDArray[np.float64]
) -> tuple[float, NDArray[np.float64]]:
    k = z.size
    eye = np.eye(k) * _STEP
    batch = np.vstack([z, z + eye, z - eye])
    f = merit(models, batch)
    grad = (f[1 : k + 1] - f[k + 1 :]) / (2.0 * _STEP)
    return float(f[0]), grad


def local_search(
    models: ResponseModels, z0: NDArray[np.float64], constraints: CodedConstraints
) -> NDArray[np.float64]:
    bounds = [(-1.0, 1.0)] * models.k

    def fun(z: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        return _fun_and_grad(models, z)

    if constraints.count == 0:
        res = minimize(fun, z0, jac=True, method="L-BFGS-B", bounds=bounds,
                       options={"maxiter": 200})
    else:
        g, h = constraints.as_inequalities()
        cons = [{"type": "ineq", "fun": lambda z: h - g @ z, "jac": lambda z: -g}]
        res = minimize(fun, z0, jac=True, method="SLSQP", bounds=bounds, constraints=cons,
                       options={"maxiter": 200, "ftol": 1e-10})
    return np.clip(np.asarray(res.x, dtype=float), -1.0, 1.0)


def deduplicate(
    z: NDArray[np.float64], order: NDArray[np.int64], tol: float, *, limit: int | None = None
) -> list[int]:
    """Indices in ``order`` whose point is farther than ``tol`` (max-norm, coded units) from
    every earlier kept one (many starts converge to the same optimum); at most ``limit``."""
    kept: list[int] = []
    for i in order:
        if not kept or np.min(np.max(np.abs(z[kept] - z[i]), axis=1)) > tol:
            kept.append(int(i))
            if limit is not None and len(kept) >= limit:
                break
    return kept


SCREEN_FACTOR = 25
"""Candidates screened per local search: evaluating D on a large space-filling sample costs
one vectorised model call, while each local search costs a hundred; starting the searches
from the best distinct candidates finds the same optima with far fewer searches wasted on
one basin."""


def screened_starts(
    models: ResponseModels,
    constraints: CodedConstraints,
    starts: int,
    *,
    seed: int,
    sampler: Sampler,
    design_points: NDArray[np.float64] | None,
    extra: NDArray[np.float64] | None,
    spread: float = 0.2,
) -> NDArray[np.float64]:
    """The ``starts`` best candidates of a screened pool, at least ``spread`` apart (coded,
    max-norm), feasible ones first; design points and ``extra`` are always in the pool."""
    pool = start_points(starts * SCREEN_FACTOR, models.k, seed=seed, sampler=sampler,
                        design_points=design_points, extra=extra)
    if constraints.count:
        ok = constraints.satisfied(pool, tol=1e-9)
        if ok.any():
            pool = pool[ok]
    order = np.argsort(merit(models, pool), kind="stable")
    chosen = deduplicate(pool, order, spread, limit=starts)
    return pool[chosen]


def _polished(
    models: ResponseModels, found: NDArray[np.float64], constraints: CodedConstraints,
    top: int, dedupe_tol: float,
) -> NDArray[np.float64]:
    """The distinct best local optima polished onto the kinks of D (:mod:`polish`)."""
    y = models.predict(found)
    order = np.lexsort((models.violation(y), -models.overall_d(y)))
    best = deduplicate(found, order, dedupe_tol)[:top]
    out = found.copy()
    for i in best:
        out[i] = polish(models, found[i], constraints)
    return out


def desirability_search(
    models: ResponseModels,
    constraints: CodedConstraints,
    *,
    starts: int,
    seed: int,
    top: int,
    design_points: NDArray[np.float64] | None = None,
    sampler: Sampler = "lhs",
    dedupe_tol: float = 0.01,
) -> SearchOutcome:
    """The ``top`` distinct local optima of D, best first; ``design_points`` are coded."""
    extra = None
    if constraints.count:
        centre = chebyshev_centre(constraints)
        extra = None if centre is None else centre[None, :]
    z0 = screened_starts(models, constraints, starts, seed=seed, sampler=sampler,
                         design_points=design_points, extra=extra)
    found = np.array([local_search(models, z, constraints) for z in z0])
    feasible = constraints.satisfied(found, tol=1e-6)
    found = found[feasible]
    warnings: list[str] = []
    if found.shape[0] == 0:  # SLSQP failed from every start: keep the feasible centre
        assert extra is not None
        found = extra
        warnings.append("the local searches did not converge to feasible points; the "
                        "reported point is the centre of the feasible region")
    found = _polished(models, found, constraints, top, dedupe_tol)
    y = models.predict(found)
    big_d = models.overall_d(y)
    viol = models.violation(y)
    order = np.lexsort((viol, -big_d))  # highest D first; among D = 0, least violation
    kept = deduplicate(found, order, dedupe_tol)[:top]
    best_d = float(big_d[kept[0]])
    if best_d == 0.0:
        warnings.append(
            "no setting in the box reaches D > 0: at least one response cannot be brought "
            "inside its limits; the solutions shown are the closest to the limits"
        )
    return SearchOutcome(models.describe(found[kept]), warnings, int(z0.shape[0]))
