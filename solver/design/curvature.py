"""The curvature test of a two-level factorial on its centre points.

A first-order model (plus interactions) cannot bend, so if the response is curved the mean
of the centre runs differs from the mean of the factorial runs. With n_F factorial and n_C
centre runs (Montgomery, *Design and Analysis of Experiments*, 8th ed., section 6.8 and
Example 11.1):

    SS_curvature = n_F n_C (ybar_F - ybar_C)^2 / (n_F + n_C),   1 degree of freedom,
    F = SS_curvature / MS_pure_error,   t = (ybar_F - ybar_C) / sqrt(MS_pe (1/n_F + 1/n_C)),

with t^2 = F. Pure error is the pooled variation of replicated settings (the centre runs,
and any replicated corners), within blocks (:func:`solver.rsm.pure_error.pure_error`).
A significant F says the first-order model is not enough here: augment to a second-order
design (axial points) instead of climbing a path of steepest ascent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import stats

from solver.errors import InputError
from solver.rsm.pure_error import pure_error

_ZERO = 1e-9


@dataclass(frozen=True)
class CurvatureTest:
    response: str
    n_factorial: int
    n_center: int
    mean_factorial: float
    mean_center: float
    sum_sq: float
    pure_error_sum_sq: float
    pure_error_df: int
    f: float
    t: float
    p: float

    @property
    def pure_error_mean_sq(self) -> float:
        return self.pure_error_sum_sq / self.pure_error_df

    def significant(self, alpha: float = 0.05) -> bool:
        return self.p < alpha

    def to_dict(self) -> dict[str, Any]:
        return {
            "response": self.response, "n_factorial": self.n_factorial,
            "n_center": self.n_center, "mean_factorial": self.mean_factorial,
            "mean_center": self.mean_center, "sum_sq": self.sum_sq, "df": 1,
            "pure_error_sum_sq": self.pure_error_sum_sq, "pure_error_df": self.pure_error_df,
            "pure_error_mean_sq": self.pure_error_mean_sq, "f": self.f, "t": self.t,
            "p": self.p, "significant_at_5pct": self.significant(),
        }


def is_center(coded: NDArray[np.float64]) -> NDArray[np.bool_]:
    return np.asarray(np.all(np.abs(coded) < _ZERO, axis=1))


def is_corner(coded: NDArray[np.float64]) -> NDArray[np.bool_]:
    return np.asarray(np.all(np.abs(np.abs(coded) - 1.0) < 1e-6, axis=1))


def curvature_test(
    coded: NDArray[np.float64],
    y: NDArray[np.float64],
    *,
    blocks: NDArray[np.int64] | None = None,
    response: str = "y",
) -> CurvatureTest:
    """The test on the runs with a value; every run must be a corner or the centre."""
    x = np.atleast_2d(np.asarray(coded, dtype=float))
    y = np.asarray(y, dtype=float)
    keep = ~np.isnan(y)
    x, y = x[keep], y[keep]
    b = None if blocks is None else np.asarray(blocks)[keep]
    centre, corner = is_center(x), is_corner(x)
    field = f"responses.{response}"
    if not np.all(centre | corner):
        raise InputError("the curvature test needs a two-level factorial with centre points; "
                         f"{int((~(centre | corner)).sum())} run(s) are neither a corner nor "
                         "the centre", field=field)
    n_c, n_f = int(centre.sum()), int(corner.sum())
    if n_c == 0 or n_f == 0:
        raise InputError(f"the curvature test needs centre runs and factorial runs, got "
                         f"{n_c} and {n_f}", field=field, hint="add centre points")
    pe = pure_error(x, y, b)
    if pe.df < 1 or not pe.sum_sq > 0:
        raise InputError("no pure error: the curvature test needs at least 2 centre runs "
                         "(or other replicates) that differ", field=field)
    yf, yc = float(y[corner].mean()), float(y[centre].mean())
    ss = n_f * n_c * (yf - yc) ** 2 / (n_f + n_c)
    ms_pe = pe.sum_sq / pe.df
    f = ss / ms_pe
    t = (yf - yc) / math.sqrt(ms_pe * (1.0 / n_f + 1.0 / n_c))
    p = float(stats.f.sf(f, 1, pe.df))
    return CurvatureTest(response, n_f, n_c, yf, yc, ss, pe.sum_sq, pe.df, f, t, p)
