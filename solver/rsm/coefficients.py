"""Coefficients in coded units with standard errors, confidence intervals and VIF.

VIF is computed as ``[(X'X)^-1]_jj * sum_i (x_ij - mean_j)^2``, which is exactly
``1 / (1 - R_j^2)`` with ``R_j^2`` from regressing term j on all other columns (intercept and
blocks included): the same definition as Design-Expert and statsmodels, without p regressions.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from solver.rsm.distributions import t_ppf
from solver.rsm.fit import TermFit
from solver.rsm.terms import term_label

NAN = float("nan")


@dataclass(frozen=True)
class CoefficientRow:
    term: str
    estimate: float
    se: float
    ci_low: float
    ci_high: float
    vif: float  # NaN for the intercept


def variance_inflation(fit: TermFit) -> list[float]:
    """VIF of each term of ``fit.terms`` (NaN for the intercept)."""
    x, cov = fit.ls.x, fit.ls.cov_unscaled
    out = [NAN]
    for col in fit.term_columns()[1:]:
        c = x[:, col] - x[:, col].mean()
        out.append(float(cov[col, col] * (c @ c)))
    return out


def coefficient_table(
    fit: TermFit, symbols: Sequence[str], confidence: float = 0.95
) -> list[CoefficientRow]:
    ls = fit.ls
    cols = fit.term_columns()
    se = np.sqrt(ls.mse * np.diag(ls.cov_unscaled)[cols])
    t = t_ppf(0.5 + confidence / 2.0, ls.df_resid) if ls.df_resid > 0 else NAN
    rows = []
    for term, col, s, vif in zip(fit.terms, cols, se, variance_inflation(fit), strict=True):
        b, s = float(ls.coef[col]), float(s)
        rows.append(CoefficientRow(term_label(term, symbols), b, s, b - t * s, b + t * s, vif))
    return rows
