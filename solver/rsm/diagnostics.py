"""Per-run residual diagnostics: is any run an outlier, or too influential?

Flags, and why these limits:

* ``leverage_one``: h_ii = 1, the run alone determines a coefficient; its residual is 0 by
  construction and no residual can reveal an error in it.
* ``outlier``: |externally studentised residual| beyond the Bonferroni-corrected two-sided
  t limit ``t(1 - 0.05 / (2 n), n - p - 1)``. Each externally studentised residual is exactly
  t-distributed with n - p - 1 df under the model; correcting for the n runs looked at keeps
  the chance of a false alarm in a clean data set at 5 % (a fixed +-3 flags too much in small
  designs and too little in large ones). It is undefined (NaN, null in the JSON) at leverage
  1, with no df for the deleted variance (n - p - 1 <= 0, e.g. every saturated fit) and when
  the fit without the run is exact; in that last case it is infinite and the run is flagged.
* ``influential``: Cook's distance > 1 (Cook & Weisberg). The 4/n rule of thumb is not used:
  in a 17-run response-surface design the structurally high-leverage edge points exceed 4/n
  routinely, so it flags designs rather than runs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from solver.rsm.distributions import t_ppf
from solver.rsm.fit import TermFit

NAN = float("nan")
OUTLIER_ALPHA = 0.05
COOKS_LIMIT = 1.0
_LEVERAGE_ONE = 1.0 - 1e-10
# a residual SS below this fraction of sum(y^2) is rounding (residuals below 1e-12 of y)
_RESIDUAL_ZERO = 1e-24
# the residual SS without a run is SSE minus the run's share: below this fraction of SSE it
# is the subtraction's rounding (about 1e-16 of SSE), not a variance
_DELETED_ZERO = 1e-12


@dataclass(frozen=True)
class RunDiagnostics:
    run: str
    actual: float
    predicted: float
    residual: float
    leverage: float
    studentized_internal: float
    studentized_external: float
    cooks_distance: float
    dffits: float
    dfbetas: dict[str, float]
    flags: list[str]


@dataclass(frozen=True)
class Diagnostics:
    runs: list[RunDiagnostics]
    outlier_limit: float  # |ext. studentised residual| above this is flagged
    cooks_limit: float


def outlier_limit(n: int, p: int, alpha: float = OUTLIER_ALPHA) -> float:
    df = n - p - 1
    return t_ppf(1.0 - alpha / (2.0 * n), df) if df > 0 else NAN


def influence_arrays(fit: TermFit) -> dict[str, NDArray[np.float64]]:
    """Leverage, studentised residuals, Cook's D, DFFITS and DFBETAS (n, p) as arrays, NaN
    where undefined: at leverage 1, with no residual df left without the run (n - p - 1 <=
    0), and, for the deleted-variance measures, where the fit without the run passes through
    every other run (its residual SS is 0 to rounding, so the ratio is rounding over
    rounding: 1e8 or NaN where it is infinite). ``exact_without`` marks those runs."""
    ls = fit.ls
    n, p = ls.n, ls.rank
    h = ls.leverage
    e = ls.residuals
    one = h > _LEVERAGE_ONE
    rounding = _RESIDUAL_ZERO * float(np.sum(ls.y**2))
    with np.errstate(divide="ignore", invalid="ignore"):
        s2 = ls.mse
        exact = ls.sse <= rounding  # the model passes through every run: no residual at all
        r = np.where(one | exact, NAN, e / np.sqrt(s2 * (1.0 - h)))
        df_del = n - p - 1
        ss_del = ls.sse - np.where(one, 0.0, e**2 / (1.0 - h))  # residual SS without the run
        exact_without = ~one & (ss_del <= max(rounding, _DELETED_ZERO * ls.sse))
        undefined = one | exact_without | (df_del <= 0)
        s2_del = np.where(undefined, NAN, ss_del / df_del if df_del > 0 else NAN)
        t = e / np.sqrt(s2_del * (1.0 - h))
        cooks = r**2 * h / (p * (1.0 - h))
        dffits = t * np.sqrt(h / (1.0 - h))
        # b - b_(i) = (X'X)^-1 x_i e_i / (1 - h_i); scaled by s_(i) sqrt([(X'X)^-1]_jj)
        delta = (ls.x @ ls.cov_unscaled) * (e / (1.0 - h))[:, None]
        dfbetas = delta / (np.sqrt(s2_del)[:, None] * np.sqrt(np.diag(ls.cov_unscaled))[None, :])
    dfbetas[one, :] = NAN
    return {
        "leverage": h,
        "studentized_internal": r,
        "studentized_external": t,
        "cooks_distance": np.where(one, NAN, cooks),
        "dffits": np.where(one, NAN, dffits),
        "dfbetas": dfbetas,
        "exact_without": (exact_without & ~exact & (df_del > 0)).astype(float),
    }


def diagnostics(
    fit: TermFit,
    run_ids: Sequence[str],
    column_labels: Sequence[str],
) -> Diagnostics:
    """Rows per fitted run, in the fitted scale (transformed when a transform was fitted, as
    Design-Expert shows them); ``column_labels`` name the DFBETAS columns of ``fit.ls.x``."""
    arr = influence_arrays(fit)
    limit = outlier_limit(fit.n, fit.ls.rank)
    rows = []
    for i, rid in enumerate(run_ids):
        flags = []
        if arr["leverage"][i] > _LEVERAGE_ONE:
            flags.append("leverage_one")
        t = arr["studentized_external"][i]
        # without the run the fit is exact: its studentised residual is infinite (undefined)
        infinite = bool(arr["exact_without"][i])
        if not math.isnan(limit) and (infinite or (not math.isnan(t) and abs(t) > limit)):
            flags.append("outlier")
        d = arr["cooks_distance"][i]
        if not math.isnan(d) and d > COOKS_LIMIT:
            flags.append("influential")
        rows.append(
            RunDiagnostics(
                run=str(rid),
                actual=float(fit.ls.y[i]),
                predicted=float(fit.ls.fitted[i]),
                residual=float(fit.ls.residuals[i]),
                leverage=float(arr["leverage"][i]),
                studentized_internal=float(arr["studentized_internal"][i]),
                studentized_external=float(t),
                cooks_distance=float(d),
                dffits=float(arr["dffits"][i]),
                dfbetas={lab: float(v) for lab, v in
                         zip(column_labels, arr["dfbetas"][i], strict=True)},
                flags=flags,
            )
        )
    return Diagnostics(rows, limit, COOKS_LIMIT)
