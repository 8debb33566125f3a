"""Step 3, add: switch the named effect on and calibrate its strength on the measured data.

Like ``demdoe calibrate`` (solver/dem/calibration/fit.py), each step is a real simulation
with the parameter set, kept as an iteration record, and the search starts from the
physics' own estimate: here the strength fitted to the interpolated signature. What is
minimised is the weighted misfit to the training settings (not a single target, so a
bounded Brent search replaces calibrate's secant on one target value), within a bracket
about the signature's estimate and a budget of simulations; the best simulated strength is
kept, not the last.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from scipy.optimize import minimize_scalar

from solver.discrepancy.simulator import Candidate


@dataclass
class StrengthCalibration:
    candidate: Candidate
    start: float
    iterations: list[tuple[float, float]] = field(default_factory=list)  # (strength, chi2)

    @property
    def strength(self) -> float:
        return min(self.iterations, key=lambda t: t[1])[0]

    @property
    def chi2(self) -> float:
        return min(t[1] for t in self.iterations)

    def as_dict(self) -> dict[str, Any]:
        return {"effect": self.candidate.name, "parameter": self.candidate.parameter,
                "start": self.start, "strength": self.strength, "chi2": self.chi2,
                "runs": len(self.iterations),
                "iterations": [{"strength": s, "chi2": c} for s, c in self.iterations]}


def calibrate_strength(candidate: Candidate, start: float,
                       misfit: Callable[[float], float], *, max_evals: int = 8
                       ) -> StrengthCalibration:
    """Minimise ``misfit(strength)`` (each call a simulation) near ``start``."""
    out = StrengthCalibration(candidate, start)

    def f(s: float) -> float:
        chi2 = misfit(float(s))
        out.iterations.append((float(s), chi2))
        return chi2

    f(start)
    span = candidate.high - candidate.low
    half = max(0.5 * abs(start), 0.1 * span)
    lo, hi = max(candidate.low, start - half), min(candidate.high, start + half)
    if max_evals > 1 and hi > lo:
        minimize_scalar(f, bounds=(lo, hi), method="bounded",
                        options={"maxiter": max_evals - 1, "xatol": 1e-3 * span})
    return out
