"""Box-Cox: which power of the response makes the model's errors most nearly normal and
constant in variance.

For each lambda the response is transformed with the geometric-mean scaling
``z = (y^lambda - 1) / (lambda * g^(lambda - 1))`` (``g ln y`` at 0), which makes residual sums
of squares comparable across lambda; the chosen model is fitted to z. The profile
log-likelihood is ``-n/2 ln(SSE(lambda) / n)`` (the Jacobian is inside the scaling), so for the
mean-only model it equals ``scipy.stats.boxcox_llf``.

The confidence interval is Design-Expert's (Box, Hunter & Hunter; Montgomery, Design and
Analysis of Experiments, sec. 15.1.1): all lambda with
``SSE(lambda) <= SSE_min * (1 + t^2(alpha/2, df) / df)``, df the residual df of the model.
The likelihood-ratio interval (``ln L >= max - chi2(1 - alpha, 1) / 2``, scipy's) is offered for
comparison.

The recommendation: no transform when lambda = 1 is inside the interval; otherwise the named
power (0.5 sqrt, 0 ln, -0.5 inverse sqrt, -1 inverse) nearest the best lambda inside the
interval; if none is inside, the power itself (rounded to 0.01). Design-Expert instead
recommends the named power nearest the best even when 1 is inside; we keep the data
untransformed unless the interval excludes 1, because a transform changes what every other
table means.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from solver.rsm.distributions import chi2_ppf_one_df, t_ppf
from solver.rsm.fit import design_matrix
from solver.rsm.linalg import independent_columns
from solver.rsm.scalar import bisect_root, golden_minimum
from solver.rsm.terms import Term
from solver.rsm.transform import NAMED_LAMBDAS, ResponseTransform, positive_shift

LAMBDA_RANGE = (-3.0, 3.0)
_GRID = np.round(np.linspace(LAMBDA_RANGE[0], LAMBDA_RANGE[1], 601), 10)


@dataclass(frozen=True)
class BoxCox:
    lambdas: NDArray[np.float64]  # grid
    ln_residual_ss: NDArray[np.float64]  # what Design-Expert plots
    log_likelihood: NDArray[np.float64]
    best: float
    ci_low: float | None  # None: the interval reaches past the searched range
    ci_high: float | None
    current: float  # lambda of the transform in use
    shift: float  # constant added so that all y > 0
    recommended: ResponseTransform
    ci_method: str
    note: str

    def contains(self, lam: float) -> bool:
        lo = -math.inf if self.ci_low is None else self.ci_low
        hi = math.inf if self.ci_high is None else self.ci_high
        return lo <= lam <= hi

    def as_dict(self) -> dict[str, object]:
        from solver.rsm.jsonable import num

        return {
            "best_lambda": num(self.best),
            "ci_low": num(self.ci_low),
            "ci_high": num(self.ci_high),
            "current_lambda": num(self.current),
            "shift": num(self.shift),
            "recommended": self.recommended.kind,
            "recommended_lambda": num(self.recommended.lam),
            "ci_method": self.ci_method,
            "note": self.note,
            "curve": {  # every 0.05 in lambda: what the Box-Cox plot draws
                "lambda": [num(v) for v in self.lambdas[::5]],
                "ln_residual_ss": [num(v) for v in self.ln_residual_ss[::5]],
            },
        }


def _scaled(y: NDArray[np.float64], lam: float) -> NDArray[np.float64]:
    g = math.exp(float(np.mean(np.log(y))))
    if abs(lam) < 1e-12:
        return g * np.log(y)
    return (np.power(y, lam) - 1.0) / (lam * g ** (lam - 1.0))


class _Projector:
    """Residual SS of any response on a fixed column space, without refitting."""

    def __init__(self, x: NDArray[np.float64]):
        keep = independent_columns(x)
        self.q, _ = np.linalg.qr(x[:, keep])
        self.df = x.shape[0] - int(keep.sum())

    def sse(self, z: NDArray[np.float64]) -> float:
        r = z - self.q @ (self.q.T @ z)
        return float(r @ r)


def box_cox(
    x_coded: NDArray[np.float64],
    y: NDArray[np.float64],
    terms: Sequence[Term],
    blocks: NDArray[np.int64] | None = None,
    *,
    current: float = 1.0,
    confidence: float = 0.95,
    ci_method: str = "t",
) -> BoxCox:
    y = np.asarray(y, dtype=float)
    shift = positive_shift(y)
    note = ""
    if shift:
        note = (f"not all values are positive: {shift:.6g} was added to every value before "
                f"the power transform")
    yy = y + shift
    levels = tuple(int(v) for v in np.unique(blocks)) if blocks is not None else ()
    proj = _Projector(design_matrix(x_coded, terms, blocks, levels))
    n = len(yy)

    def sse(lam: float) -> float:
        return proj.sse(_scaled(yy, lam))

    ss = np.array([sse(float(lam)) for lam in _GRID])
    i = int(np.argmin(ss))
    lo_b = _GRID[max(i - 1, 0)]
    hi_b = _GRID[min(i + 1, len(_GRID) - 1)]
    if hi_b > lo_b:
        found = golden_minimum(sse, float(lo_b), float(hi_b), xtol=1e-8)
        best = found if sse(found) <= ss[i] else float(_GRID[i])
    else:
        best = float(_GRID[i])
    ss_min = sse(best)
    if ci_method == "t":
        df = proj.df
        if df <= 0 or not ss_min > 0:
            raise ValueError("Box-Cox needs residual degrees of freedom and a non-exact fit")
        t = t_ppf(0.5 + confidence / 2.0, df)
        limit = math.log(ss_min * (1.0 + t * t / df))
    elif ci_method == "chi2":
        limit = math.log(ss_min) + chi2_ppf_one_df(confidence) / n
    else:
        raise ValueError(f"unknown ci_method {ci_method!r}")

    def excess(lam: float) -> float:
        return math.log(sse(lam)) - limit

    ci_low = ci_high = None
    if excess(LAMBDA_RANGE[0]) > 0:
        ci_low = bisect_root(excess, LAMBDA_RANGE[0], best, xtol=1e-9)
    if excess(LAMBDA_RANGE[1]) > 0:
        ci_high = bisect_root(excess, best, LAMBDA_RANGE[1], xtol=1e-9)
    with np.errstate(divide="ignore"):
        ln_ss = np.log(ss)
    result = BoxCox(
        lambdas=_GRID.copy(),
        ln_residual_ss=ln_ss,
        log_likelihood=-0.5 * n * (ln_ss - math.log(n)),
        best=best,
        ci_low=ci_low,
        ci_high=ci_high,
        current=current,
        shift=shift,
        recommended=ResponseTransform(),
        ci_method=ci_method,
        note=note,
    )
    return _with_recommendation(result)


def _with_recommendation(bc: BoxCox) -> BoxCox:
    from dataclasses import replace

    if bc.contains(1.0):
        rec = ResponseTransform()
    else:
        inside = [lam for lam in NAMED_LAMBDAS.values() if bc.contains(lam)]
        lam = min(inside, key=lambda v: abs(v - bc.best)) if inside else round(bc.best, 2)
        rec = ResponseTransform.of_lambda(lam, bc.shift)
    return replace(bc, recommended=rec)


def log_likelihood(
    x_coded: NDArray[np.float64],
    y: NDArray[np.float64],
    terms: Sequence[Term],
    lam: float,
    blocks: NDArray[np.int64] | None = None,
) -> float:
    """Profile log-likelihood of ``lam`` for positive ``y`` (for checks and plots)."""
    levels = tuple(int(v) for v in np.unique(blocks)) if blocks is not None else ()
    proj = _Projector(design_matrix(x_coded, terms, blocks, levels))
    n = len(y)
    return -0.5 * n * math.log(proj.sse(_scaled(np.asarray(y, dtype=float), lam)) / n)
