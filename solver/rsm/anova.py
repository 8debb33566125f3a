"""The ANOVA of a fitted model and its fit statistics, as Design-Expert prints them.

Sums of squares of terms are Type III (partial): each term adjusted for every other term in
the model, ``SS_j = b_j^2 / [(X'X)^-1]_jj``, which equals the drop in residual SS when the term
alone is removed. Blocks are removed first (sequentially, after the mean) and get no F test,
because blocks are a restriction on randomisation, not a factor. R^2 and its relatives are
computed on the variation left after blocks (``SS_model + SS_residual``), as Design-Expert
does; ``r2_blocks_in_model`` is the other convention (blocks counted as explained variation).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from solver.rsm.distributions import f_sf
from solver.rsm.fit import TermFit
from solver.rsm.linalg import least_squares
from solver.rsm.pure_error import LackOfFit
from solver.rsm.terms import term_label

NAN = float("nan")


@dataclass(frozen=True)
class AnovaRow:
    source: str
    sum_sq: float
    df: int
    mean_sq: float = NAN
    f: float = NAN
    p: float = NAN


@dataclass(frozen=True)
class FitStatistics:
    std_dev: float
    mean: float
    cv_pct: float
    r2: float
    adj_r2: float
    pred_r2: float
    press: float
    adeq_precision: float
    neg2_log_likelihood: float
    aicc: float
    bic: float
    # R^2 with the blocks counted as explained (R's lm, Minitab): (SS_block + SS_model) /
    # SS_cor_total; equals r2 without blocks. r2 is Design-Expert's, after the blocks.
    r2_blocks_in_model: float = NAN


def f_test(ms: float, ms_error: float, df: int, df_error: int) -> tuple[float, float]:
    if df <= 0 or df_error <= 0 or not ms_error > 0:
        return NAN, NAN
    f = ms / ms_error
    return f, f_sf(f, df, df_error)


def _sse_of_first(fit: TermFit, n_cols: int) -> float:
    """Residual SS of the fit on the first ``n_cols`` columns (intercept, blocks)."""
    return least_squares(fit.ls.x[:, :n_cols], fit.ls.y).sse


def block_sum_of_squares(fit: TermFit) -> float:
    if fit.n_block_cols == 0:
        return 0.0
    return _sse_of_first(fit, 1) - _sse_of_first(fit, 1 + fit.n_block_cols)


def model_sum_of_squares(fit: TermFit) -> float:
    """Variation the model terms explain after the mean and the blocks."""
    return _sse_of_first(fit, 1 + fit.n_block_cols) - fit.ls.sse


def type3_sum_of_squares(fit: TermFit) -> list[float]:
    """Partial SS of each non-intercept term, in ``fit.terms`` order."""
    ls = fit.ls
    out = []
    for col in fit.term_columns()[1:]:
        out.append(float(ls.coef[col] ** 2 / ls.cov_unscaled[col, col]))
    return out


def anova_rows(
    fit: TermFit, symbols: Sequence[str], lof: LackOfFit | None
) -> list[AnovaRow]:
    """Block, Model, each term, Residual, Lack of Fit, Pure Error, Cor Total."""
    ls = fit.ls
    mse = ls.mse
    rows: list[AnovaRow] = []
    if fit.n_block_cols:
        ss_b = block_sum_of_squares(fit)
        rows.append(AnovaRow("Block", ss_b, fit.n_block_cols, ss_b / fit.n_block_cols))
    df_model = len(fit.terms) - 1
    ss_model = model_sum_of_squares(fit)
    ms_model = ss_model / df_model if df_model else NAN
    rows.append(AnovaRow("Model", ss_model, df_model, ms_model,
                         *f_test(ms_model, mse, df_model, ls.df_resid)))
    for term, ss in zip(fit.terms[1:], type3_sum_of_squares(fit), strict=True):
        f, p = f_test(ss, mse, 1, ls.df_resid)
        rows.append(AnovaRow(term_label(term, symbols), ss, 1, ss, f, p))
    rows.append(AnovaRow("Residual", ls.sse, ls.df_resid, mse))
    if lof is not None:
        rows.append(AnovaRow("Lack of Fit", lof.sum_sq, lof.df, lof.mean_sq, lof.f, lof.p))
        pe = lof.pure_error
        rows.append(AnovaRow("Pure Error", pe.sum_sq, pe.df, pe.mean_sq))
    ss_total = _sse_of_first(fit, 1)
    rows.append(AnovaRow("Cor Total", ss_total, ls.n - 1))
    return rows


def press(fit: TermFit) -> float:
    """Sum of squared leave-one-out prediction errors, ``sum (e_i / (1 - h_ii))^2``.

    Infinite (returned as NaN) when a run has leverage 1: leaving it out makes its own
    prediction impossible, which Design-Expert shows as N/A.
    """
    h = fit.ls.leverage
    if np.any(h > 1.0 - 1e-10):
        return NAN
    return float(np.sum((fit.ls.residuals / (1.0 - h)) ** 2))


def information_criteria(n: int, sse: float, n_coef: int) -> tuple[float, float, float]:
    """-2 log-likelihood, AICc and BIC of a Gaussian linear model.

    The maximum-likelihood variance is ``SSE / n``, so ``-2 ln L = n ln(2 pi SSE / n) + n``.
    The parameter count is the number of coefficients plus one for the error variance
    (Burnham & Anderson), which is what makes AICc infinite for a saturated model.
    """
    if n - n_coef <= 0 or not sse > 0:
        return NAN, NAN, NAN
    m2ll = n * math.log(2.0 * math.pi * sse / n) + n
    k = n_coef + 1
    aicc = m2ll + 2 * k + (2 * k * (k + 1) / (n - k - 1) if n - k - 1 > 0 else math.inf)
    bic = m2ll + k * math.log(n)
    return m2ll, aicc, bic


def adequate_precision(fit: TermFit) -> float:
    """Design-Expert's signal-to-noise ratio.

    ``(max yhat - min yhat) / sqrt(mean V(yhat))`` over the design points, with
    ``mean V(yhat) = p * sigma^2 / n``: the average of ``sigma^2 h_ii`` over the runs, since the
    leverages sum to p, the number of estimated coefficients (intercept and blocks included).
    Values above 4 say the model discriminates.
    """
    ls = fit.ls
    avg_var = ls.rank * ls.mse / ls.n
    if not avg_var > 0:
        return NAN
    return float((ls.fitted.max() - ls.fitted.min()) / math.sqrt(avg_var))


def fit_statistics(fit: TermFit) -> FitStatistics:
    ls = fit.ls
    ss_model = model_sum_of_squares(fit)
    df_model = len(fit.terms) - 1
    ss_adj_total = ss_model + ls.sse  # variation after the mean and the blocks
    df_adj_total = df_model + ls.df_resid
    std = math.sqrt(ls.mse) if ls.df_resid > 0 else NAN
    mean = float(np.mean(ls.y))
    r2 = ss_model / ss_adj_total if ss_adj_total > 0 else NAN
    adj = (
        1.0 - ls.mse / (ss_adj_total / df_adj_total)
        if ls.df_resid > 0 and ss_adj_total > 0
        else NAN
    )
    pr = press(fit)
    pred = 1.0 - pr / ss_adj_total if ss_adj_total > 0 and not math.isnan(pr) else NAN
    m2ll, aicc, bic = information_criteria(ls.n, ls.sse, ls.rank)
    ss_cor_total = _sse_of_first(fit, 1)
    r2_all = 1.0 - ls.sse / ss_cor_total if ss_cor_total > 0 else NAN
    return FitStatistics(
        std_dev=std,
        mean=mean,
        cv_pct=100.0 * std / mean if mean != 0 else NAN,
        r2=r2,
        adj_r2=adj,
        pred_r2=pred,
        press=pr,
        adeq_precision=adequate_precision(fit),
        neg2_log_likelihood=m2ll,
        aicc=aicc,
        bic=bic,
        r2_blocks_in_model=r2_all,
    )
