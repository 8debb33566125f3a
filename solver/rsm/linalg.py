"""Least squares with aliasing detected column by column.

Designed experiments often ask for more terms than the design can separate (the cubic of a
Box-Behnken design, a term confounded with blocks). Design-Expert then reports those terms as
*aliased* and fits the rest; it does not stop. Detecting aliasing in column order (a column is
aliased when it lies in the span of the columns before it) reproduces that: the higher-order
term is the one reported, never the main effect it is confounded with. A pivoted QR would pick
columns by size instead and could drop a main effect.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

# A column whose part orthogonal to the earlier columns is below this fraction of its own
# length is taken as a linear combination of them. Coded polynomial columns are of order 1,
# so 1e-8 is far above rounding error and far below any genuine design difference.
ALIAS_TOLERANCE = 1e-8


def independent_columns(x: NDArray[np.float64], tol: float = ALIAS_TOLERANCE) -> NDArray[np.bool_]:
    """Mask of columns that are not linear combinations of the columns to their left."""
    n, p = x.shape
    keep = np.zeros(p, dtype=bool)
    basis = np.empty((n, 0))
    for j in range(p):
        col = x[:, j]
        norm = float(np.linalg.norm(col))
        if norm == 0.0:
            continue
        v = col / norm
        for _ in range(2):  # twice is enough (Kahan): keeps the basis orthogonal to rounding
            v = v - basis @ (basis.T @ v)
        rest = float(np.linalg.norm(v))
        if rest > tol:
            keep[j] = True
            basis = np.column_stack([basis, v / rest])
    return keep


@dataclass(frozen=True)
class LeastSquares:
    """An ordinary least-squares fit of full-column-rank ``x`` (n, p) to ``y`` (n,)."""

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    coef: NDArray[np.float64]  # (p,)
    cov_unscaled: NDArray[np.float64]  # (X'X)^-1, (p, p)
    fitted: NDArray[np.float64]
    residuals: NDArray[np.float64]
    leverage: NDArray[np.float64]  # diagonal of the hat matrix
    q: NDArray[np.float64]  # orthonormal basis of the column space (n, p)

    @property
    def n(self) -> int:
        return int(self.x.shape[0])

    @property
    def rank(self) -> int:
        return int(self.x.shape[1])

    @property
    def df_resid(self) -> int:
        return self.n - self.rank

    @property
    def sse(self) -> float:
        return float(self.residuals @ self.residuals)

    @property
    def mse(self) -> float:
        """Residual mean square; NaN when no degree of freedom is left for it."""
        return self.sse / self.df_resid if self.df_resid > 0 else float("nan")


def back_substitute(r: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Solve ``R z = b`` for upper-triangular R (b a vector or columns), row by row from the
    bottom: what scipy.linalg.solve_triangular does, without its start-up cost (numpy has no
    triangular solver, and R here is p x p with p of order ten)."""
    p = r.shape[0]
    z = np.array(b, dtype=float, copy=True)
    for i in range(p - 1, -1, -1):
        z[i] = (z[i] - r[i, i + 1:] @ z[i + 1:]) / r[i, i]
    return z


def least_squares(x: NDArray[np.float64], y: NDArray[np.float64]) -> LeastSquares:
    """Fit by economic QR (no normal equations: they square the condition number)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    n, p = x.shape
    if p == 0:
        zero = np.zeros(n)
        return LeastSquares(x, y, np.zeros(0), np.zeros((0, 0)), zero, y.copy(), zero,
                            np.empty((n, 0)))
    q, r = np.linalg.qr(x, mode="reduced")
    coef = back_substitute(r, q.T @ y)
    r_inv = back_substitute(r, np.eye(p))
    cov = r_inv @ r_inv.T
    fitted = x @ coef
    leverage = np.minimum(np.einsum("ij,ij->i", q, q), 1.0)
    return LeastSquares(x, y, coef, cov, fitted, y - fitted, leverage, q)


def residual_sum_of_squares(x: NDArray[np.float64], y: NDArray[np.float64]) -> tuple[float, int]:
    """SSE and rank of the fit of ``y`` on the estimable columns of ``x`` (aliasing allowed)."""
    keep = independent_columns(x)
    fit = least_squares(x[:, keep], y)
    return fit.sse, fit.rank
