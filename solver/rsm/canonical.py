"""Canonical analysis of a second-order model.

Writing the fitted surface as ``yhat = b0 + x'b + x'Bx`` (B symmetric, ``B_ii`` the square
coefficients, ``B_ij`` half the interaction coefficients), the stationary point is
``x_s = -B^-1 b / 2`` and ``yhat_s = b0 + x_s'b / 2``. The eigenvalues of B give the surface's
curvature along its principal axes: all negative, a maximum; all positive, a minimum; mixed
signs, a saddle. An eigenvalue that is small against the largest (below ``RIDGE_RATIO`` of it
in size) means the surface is nearly flat along that axis: a ridge, where the stationary point
is poorly determined and often far away, and many settings give nearly the same response.
The nature is always one of the three (a ridge of a maximum is still a maximum); ``ridge``
says apart whether such a flat axis exists.

Only models with curvature terms have a canonical form: a 2FI model (degree 2 but no square)
has none, by the contract, although its B matrix is not zero.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from solver.rsm.terms import Term, term_degree

RIDGE_RATIO = 0.05


@dataclass(frozen=True)
class Canonical:
    stationary_coded: NDArray[np.float64] | None  # None when B is singular
    predicted: float  # fitted scale (transformed, if a transform was fitted)
    eigenvalues: NDArray[np.float64]  # ascending
    eigenvectors: NDArray[np.float64]  # columns, matching eigenvalues
    nature: str  # maximum | minimum | saddle (by the signs of the eigenvalues)
    ridge: bool  # an eigenvalue near zero against the largest: a flat axis
    inside_region: bool  # stationary point inside the coded box [-1, 1]^k (see analysis)


def quadratic_parts(
    terms: Sequence[Term], coef: ArrayLike, k: int
) -> tuple[float, NDArray[np.float64], NDArray[np.float64]] | None:
    """(b0, b, B) of a model of degree 2 with at least one square term, else None."""
    if not terms or max(term_degree(t) for t in terms) != 2 or not any(max(t) == 2 for t in terms):
        return None
    b0 = 0.0
    b = np.zeros(k)
    big = np.zeros((k, k))
    for t, c in zip(terms, np.asarray(coef, dtype=float).tolist(), strict=True):
        idx = [i for i, e in enumerate(t) for _ in range(e)]
        if not idx:
            b0 = float(c)
        elif len(idx) == 1:
            b[idx[0]] = c
        elif idx[0] == idx[1]:
            big[idx[0], idx[0]] = c
        else:
            big[idx[0], idx[1]] = big[idx[1], idx[0]] = c / 2.0
    return b0, b, big


def canonical_analysis(terms: Sequence[Term], coef: ArrayLike, k: int) -> Canonical | None:
    parts = quadratic_parts(terms, coef, k)
    if parts is None:
        return None
    b0, b, big = parts
    vals, vecs = np.linalg.eigh(big)
    scale = float(np.max(np.abs(vals)))
    small = np.abs(vals) < RIDGE_RATIO * scale if scale > 0 else np.ones(k, dtype=bool)
    ridge = bool(small.any())
    singular = bool((np.abs(vals) < 1e-12 * max(scale, 1e-300)).any())
    xs: NDArray[np.float64] | None = None
    yhat = float("nan")
    if not singular:
        xs = np.asarray(-0.5 * np.linalg.solve(big, b), dtype=float)
        yhat = float(b0 + 0.5 * xs @ b)
    if scale == 0.0:
        return None  # no curvature at all: nothing to analyse
    significant = np.abs(vals) >= 1e-12 * scale
    if (vals[significant] < 0).all():
        nature = "maximum"
    elif (vals[significant] > 0).all():
        nature = "minimum"
    else:
        nature = "saddle"
    inside = bool(xs is not None and np.all(np.abs(xs) <= 1.0 + 1e-9))
    return Canonical(xs, yhat, vals, vecs, nature, ridge, inside)
