"""Hierarchical backward reduction of a model.

At each step only terms that no other model term contains may leave (A stays while AB, A^2 or
A^2B is in the model), so the reduced model stays hierarchical and its actual-unit equation
keeps meaning the same function whatever the factors' units; the intercept never leaves.

* ``p_value``: remove the removable term with the largest Type III p-value while it exceeds
  ``alpha_out`` (Design-Expert's "backward, alpha out").
* ``aicc``: remove the removable term whose removal lowers AICc most, while any removal lowers
  it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from solver.rsm.anova import fit_statistics, type3_sum_of_squares
from solver.rsm.distributions import f_sf
from solver.rsm.fit import TermFit, fit_terms
from solver.rsm.terms import Term, term_degree


@dataclass(frozen=True)
class Reduction:
    fit: TermFit
    removed: tuple[Term, ...]  # in the order they left


def contains(big: Term, small: Term) -> bool:
    return big != small and all(b >= s for b, s in zip(big, small, strict=True))


def removable(terms: Sequence[Term]) -> list[Term]:
    """Terms that may leave without breaking hierarchy (never the intercept)."""
    return [
        t for t in terms
        if term_degree(t) > 0 and not any(contains(other, t) for other in terms)
    ]


def type3_p_values(fit: TermFit) -> dict[Term, float]:
    ls = fit.ls
    out: dict[Term, float] = {}
    for term, ss in zip(fit.terms[1:], type3_sum_of_squares(fit), strict=True):
        if ls.df_resid > 0 and ls.mse > 0:
            out[term] = f_sf(ss / ls.mse, 1, ls.df_resid)
        else:
            out[term] = math.nan
    return out


def backward_reduce(
    x_coded: NDArray[np.float64],
    y: NDArray[np.float64],
    terms: Sequence[Term],
    blocks: NDArray[np.int64] | None,
    method: str,
    alpha_out: float = 0.1,
) -> Reduction:
    if method not in ("p_value", "aicc"):
        raise ValueError(f"unknown reduction method {method!r}")
    fit = fit_terms(x_coded, y, terms, blocks)
    removed: list[Term] = []
    while True:
        candidates = removable(fit.terms)
        if not candidates:
            break
        if method == "p_value":
            pvals = type3_p_values(fit)
            worst = max(candidates, key=lambda t: (pvals[t], term_degree(t)))
            if math.isnan(pvals[worst]) or pvals[worst] <= alpha_out:
                break
            chosen = worst
            new_fit = fit_terms(x_coded, y, [t for t in fit.terms if t != chosen], blocks)
        else:
            current = fit_statistics(fit).aicc
            trials = {
                t: fit_terms(x_coded, y, [u for u in fit.terms if u != t], blocks)
                for t in candidates
            }
            aicc = {t: fit_statistics(f).aicc for t, f in trials.items()}
            chosen = min(candidates, key=lambda t: (aicc[t], -term_degree(t)))
            if not aicc[chosen] < current:
                break
            new_fit = trials[chosen]
        removed.append(chosen)
        fit = new_fit
    return Reduction(fit, tuple(removed))
