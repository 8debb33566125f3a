"""Pure error and lack of fit from replicated design points.

Pure error is the residual of the *saturated* model: one mean per distinct design point (rows
with identical coded settings), plus the block effects. With no blocks that is the textbook
pooled within-group sum of squares; with blocks it also removes the block shift between
replicates that sit in different blocks, so that lack of fit stays the residual's part that a
richer polynomial could explain, and is never negative.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from solver.rsm.distributions import f_sf
from solver.rsm.fit import TermFit, block_columns
from solver.rsm.linalg import residual_sum_of_squares

# Coded settings equal to this many decimals count as the same design point.
_DECIMALS = 9


@dataclass(frozen=True)
class PureError:
    sum_sq: float
    df: int
    n_points: int  # distinct design points

    @property
    def mean_sq(self) -> float:
        return self.sum_sq / self.df if self.df > 0 else float("nan")


@dataclass(frozen=True)
class LackOfFit:
    sum_sq: float
    df: int
    mean_sq: float
    f: float
    p: float
    pure_error: PureError


def point_groups(x_coded: NDArray[np.float64]) -> NDArray[np.int64]:
    """Group number of each run: runs with the same coded settings share one."""
    rounded = np.round(np.asarray(x_coded, dtype=float), _DECIMALS) + 0.0  # -0.0 -> 0.0
    _, inverse = np.unique(rounded, axis=0, return_inverse=True)
    return np.asarray(inverse, dtype=np.int64).reshape(-1)


def pure_error(
    x_coded: NDArray[np.float64],
    y: NDArray[np.float64],
    blocks: NDArray[np.int64] | None = None,
) -> PureError:
    groups = point_groups(x_coded)
    n_points = int(groups.max()) + 1 if len(groups) else 0
    cells = np.zeros((len(y), n_points))
    cells[np.arange(len(y)), groups] = 1.0
    levels = tuple(int(v) for v in np.unique(blocks)) if blocks is not None else ()
    x = np.column_stack([np.ones(len(y)), block_columns(blocks, levels, len(y)), cells])
    sse, rank = residual_sum_of_squares(x, np.asarray(y, dtype=float))
    df = len(y) - rank
    return PureError(sse if df > 0 else 0.0, df, n_points)


def lack_of_fit(fit: TermFit, pe: PureError) -> LackOfFit | None:
    """The lack-of-fit test of ``fit``; None when there is no pure error to test against."""
    if pe.df <= 0:
        return None
    ss = max(fit.ls.sse - pe.sum_sq, 0.0)
    df = fit.ls.df_resid - pe.df
    if df <= 0:
        return LackOfFit(ss, df, float("nan"), float("nan"), float("nan"), pe)
    ms = ss / df
    f = ms / pe.mean_sq if pe.mean_sq > 0 else float("inf")
    p = f_sf(f, df, pe.df) if np.isfinite(f) else 0.0
    return LackOfFit(ss, df, ms, f, p, pe)
