"""Step 2, name: which candidate explains the residuals, scored by BIC.

Each candidate has one fitted strength, so BIC = chi2 + ln(n) (chi2 = -2 ln L up to a
constant with the variances known) against chi2 for "no effect". The verdict follows the
usual evidence scale on BIC differences (Kass & Raftery 1995: > 6 strong, < 2 not worth
more than a mention):

* ``none``: no significant disagreement; or no candidate beats "no effect" by 6; or the
  best candidate leaves a residual that is itself significant (the library does not hold
  what is missing; naming the least bad would be a lie).
* ``ambiguous``: other candidates within 2 of the best; the discriminating experiment
  (solver/discrepancy/discriminate.py) says where to measure to tell them apart.
* ``named``: one candidate clearly best.

A switch whose explanation an existing parameter matches as well (within 2) is
``absorbed_by_existing``: re-calibrating what the model has would absorb it, so it cannot be
named alone.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from solver.discrepancy.signature import Signature, fit_strength
from solver.discrepancy.significance import misfit_p
from solver.discrepancy.simulator import Candidate

STRONG = 6.0
"""BIC units by which the best candidate must beat "no effect"."""
TIE = 2.0
"""BIC units within which candidates are indistinguishable."""
FIT_ALPHA = 0.01
"""Level at which the best candidate's leftover residual counts as unexplained."""


@dataclass(frozen=True)
class Score:
    candidate: Candidate
    strength: float
    chi2: float
    bic: float
    p_fit: float


@dataclass(frozen=True)
class Naming:
    verdict: str  # named | ambiguous | none
    reason: str
    effect: str | None
    scores: list[Score]
    null_bic: float
    tied: list[str]
    absorbed: dict[str, bool]

    def candidates_doc(self) -> list[dict[str, Any]]:
        if not self.scores:
            return []
        best = min(s.bic for s in self.scores)
        bics = np.array([self.null_bic] + [s.bic for s in self.scores])
        w = np.exp(-(bics - bics.min()) / 2.0)
        w /= w.sum()
        return [{"name": s.candidate.name, "kind": s.candidate.kind,
                 "parameter": s.candidate.parameter, "score": s.bic,
                 "delta_bic": s.bic - best, "delta_bic_vs_none": s.bic - self.null_bic,
                 "weight": float(w[i + 1]), "strength": s.strength, "chi2": s.chi2,
                 "p_fit": s.p_fit, "absorbed_by_existing": self.absorbed[s.candidate.name]}
                for i, s in enumerate(self.scores)]

    def best(self) -> Score | None:
        return self.scores[0] if self.scores else None


def score(candidates: Sequence[Candidate], signatures: Mapping[str, Signature],
          e: NDArray[np.float64], var: NDArray[np.float64], df: float) -> list[Score]:
    """Every candidate's fitted strength and BIC, best first."""
    n = e.size
    out = []
    for c in candidates:
        s, chi2 = fit_strength(signatures[c.name], e, var, c.low, c.high)
        out.append(Score(c, s, chi2, chi2 + math.log(n), misfit_p(chi2, n - 1, df)))
    return sorted(out, key=lambda x: x.bic)


def absorbed_by_existing(scores: Sequence[Score]) -> dict[str, bool]:
    existing = [s.bic for s in scores if s.candidate.kind == "existing"]
    return {s.candidate.name: s.candidate.kind == "switch" and any(
        b <= s.bic + TIE for b in existing) for s in scores}


def decide(significant: bool, scores: list[Score], e: NDArray[np.float64],
           var: NDArray[np.float64]) -> Naming:
    """The verdict from the scores (see the module docstring)."""
    null_bic = float(np.sum(e ** 2 / var))
    absorbed = absorbed_by_existing(scores)
    if not significant:
        return Naming("none", "no_disagreement", None, scores, null_bic, [], absorbed)
    if not scores or scores[0].bic > null_bic - STRONG:
        return Naming("none", "no_candidate_explains", None, scores, null_bic, [], absorbed)
    best = scores[0]
    if best.p_fit < FIT_ALPHA:
        return Naming("none", "unexplained_residual", None, scores, null_bic, [], absorbed)
    tied = [s.candidate.name for s in scores if s.bic - best.bic < TIE]
    if len(tied) > 1:
        return Naming("ambiguous", "indistinguishable", None, scores, null_bic, tied, absorbed)
    name = best.candidate.name
    return Naming("named", "clearly_best", name, scores, null_bic, [name], absorbed)
