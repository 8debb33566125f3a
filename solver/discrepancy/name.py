"""Step 2, name: which candidate explains the residuals, scored by BIC.

Each single candidate has one fitted strength, so BIC = chi2 + ln(n) (chi2 = -2 ln L up to
a constant with the variances known) against chi2 for "no effect". When the best single
candidate leaves a significant residual, pairs of the leading candidates are tried (two
strengths, signatures added: BIC = chi2 + 2 ln(n)). The verdict follows the usual evidence
scale on BIC differences (Kass & Raftery 1995: > 6 strong, < 2 not worth more than a
mention):

* ``none``: no significant disagreement; or nothing beats "no effect" by 6; or the best
  explanation leaves a residual that is itself significant (the library does not hold what
  is missing; naming the least bad would be a lie).
* ``ambiguous``: other explanations within 2 of the best; the discriminating experiment
  (solver/discrepancy/discriminate.py) says where to measure to tell them apart.
* ``named``: one explanation clearly best (a pair is named ``a+b``).

A switch whose explanation an existing parameter matches as well (within 2) is
``absorbed_by_existing``: re-calibrating what the model has would absorb it, so it cannot be
named alone.
"""

from __future__ import annotations

import itertools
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
"""BIC units by which the best explanation must beat "no effect" (and a pair the best
single candidate)."""
TIE = 2.0
"""BIC units within which explanations are indistinguishable."""
FIT_ALPHA = 0.01
"""Level at which an explanation's leftover residual counts as unexplained."""
PAIR_POOL = 4
"""Pairs are formed from this many leading single candidates."""


@dataclass(frozen=True)
class Score:
    """One explanation: a candidate (or a pair) with fitted strengths."""

    members: tuple[Candidate, ...]
    strengths: tuple[float, ...]
    chi2: float
    bic: float
    p_fit: float

    @property
    def name(self) -> str:
        return "+".join(c.name for c in self.members)

    @property
    def kind(self) -> str:
        kinds = {c.kind for c in self.members}
        return kinds.pop() if len(kinds) == 1 else "mixed"

    def strength_doc(self) -> float | dict[str, float]:
        if len(self.members) == 1:
            return self.strengths[0]
        return {c.name: s for c, s in zip(self.members, self.strengths, strict=True)}


@dataclass(frozen=True)
class Naming:
    verdict: str  # named | ambiguous | none
    reason: str
    scores: list[Score]  # best first
    null_bic: float
    tied: list[str]
    absorbed: dict[str, bool]

    @property
    def effect(self) -> str | None:
        return self.scores[0].name if self.verdict == "named" else None

    def best(self) -> Score | None:
        return self.scores[0] if self.scores else None

    def candidates_doc(self) -> list[dict[str, Any]]:
        if not self.scores:
            return []
        best = self.scores[0].bic
        bics = np.array([self.null_bic] + [s.bic for s in self.scores])
        w = np.exp(-(bics - bics.min()) / 2.0)
        w /= w.sum()
        return [{"name": s.name, "kind": s.kind,
                 "parameter": "+".join(c.parameter for c in s.members), "score": s.bic,
                 "delta_bic": s.bic - best, "delta_bic_vs_none": s.bic - self.null_bic,
                 "weight": float(w[i + 1]), "strength": s.strength_doc(), "chi2": s.chi2,
                 "p_fit": s.p_fit, "absorbed_by_existing": self.absorbed.get(s.name, False)}
                for i, s in enumerate(self.scores)]


def score(candidates: Sequence[Candidate], signatures: Mapping[str, Signature],
          e: NDArray[np.float64], var: NDArray[np.float64], df: float) -> list[Score]:
    """Every single candidate's fitted strength and BIC, best first."""
    n = e.size
    out = []
    for c in candidates:
        s, chi2 = fit_strength(signatures[c.name], e, var, c.low, c.high)
        out.append(Score((c,), (s,), chi2, chi2 + math.log(n), misfit_p(chi2, n - 1, df)))
    return sorted(out, key=lambda x: x.bic)


def score_pairs(singles: Sequence[Score], signatures: Mapping[str, Signature],
                e: NDArray[np.float64], var: NDArray[np.float64], df: float) -> list[Score]:
    """Pairs of the leading single candidates, strengths fitted by coordinate descent
    (each step is an exact one-strength fit, so the misfit never rises)."""
    n = e.size
    out: list[Score] = []
    if n < 4:
        return out
    for a, b in itertools.combinations(singles[:PAIR_POOL], 2):
        ca, cb = a.members[0], b.members[0]
        sa, sb = a.strengths[0], 0.0
        chi2 = math.inf
        for _ in range(30):
            sb, _c = fit_strength(signatures[cb.name], e - signatures[ca.name].at(sa), var,
                                  cb.low, cb.high)
            sa, new = fit_strength(signatures[ca.name], e - signatures[cb.name].at(sb), var,
                                   ca.low, ca.high)
            if chi2 - new < 1e-9:
                chi2 = new
                break
            chi2 = new
        out.append(Score((ca, cb), (sa, sb), chi2, chi2 + 2.0 * math.log(n),
                         misfit_p(chi2, n - 2, df)))
    return sorted(out, key=lambda x: x.bic)


def absorbed_by_existing(scores: Sequence[Score], null_bic: float) -> dict[str, bool]:
    """A switch that explains something (beats "no effect") which an existing parameter
    explains as well; a switch that explains nothing is not absorbed, just not it."""
    existing = [s.bic for s in scores if s.kind == "existing"]
    return {s.name: s.kind == "switch" and s.bic < null_bic
            and any(b <= s.bic + TIE for b in existing)
            for s in scores if len(s.members) == 1}


def decide(significant: bool, singles: list[Score], signatures: Mapping[str, Signature],
           e: NDArray[np.float64], var: NDArray[np.float64], df: float) -> Naming:
    """The verdict from the scores (see the module docstring)."""
    null_bic = float(np.sum(e ** 2 / var))
    absorbed = absorbed_by_existing(singles, null_bic)
    if not significant:
        return Naming("none", "no_disagreement", singles, null_bic, [], absorbed)
    scores = list(singles)
    if scores and scores[0].p_fit < FIT_ALPHA:
        pairs = score_pairs(singles, signatures, e, var, df)
        if pairs and pairs[0].bic < scores[0].bic - STRONG:
            scores = sorted(scores + pairs, key=lambda x: x.bic)
    if not scores or scores[0].bic > null_bic - STRONG:
        return Naming("none", "no_candidate_explains", scores, null_bic, [], absorbed)
    best = scores[0]
    if best.p_fit < FIT_ALPHA:
        return Naming("none", "unexplained_residual", scores, null_bic, [], absorbed)
    tied = [s.name for s in scores if s.bic - best.bic < TIE]
    if len(tied) > 1:
        return Naming("ambiguous", "indistinguishable", scores, null_bic, tied, absorbed)
    return Naming("named", "clearly_best", scores, null_bic, [best.name], absorbed)
