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

import numpy as np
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


def bracket(candidate: Candidate, start: float) -> tuple[float, float]:
    """Where the strength is searched: about the signature's estimate, inside the range."""
    span = candidate.high - candidate.low
    half = max(0.5 * abs(start), 0.1 * span)
    return max(candidate.low, start - half), min(candidate.high, start + half)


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
    lo, hi = bracket(candidate, start)
    if max_evals > 1 and hi > lo:
        minimize_scalar(f, bounds=(lo, hi), method="bounded",
                        options={"maxiter": max_evals - 1, "xatol": 1e-3 * span})
    return out


def calibrate_strength_batched(candidate: Candidate, start: float,
                               misfits: Callable[[list[float]], list[float]], *,
                               max_evals: int = 8) -> StrengthCalibration:
    """The same search in two rounds of simulations instead of one per step.

    Why: each of Brent's steps waits for the one before, so on a service every step is a
    batch of runs and a replay (on DEM, the longest run of each batch). Here the first
    round is ``start`` and an even grid over the same bracket, all independent
    (``misfits`` takes them at once: one batch); the second is one strength, the vertex of
    the parabola through the best grid point and its neighbours (the misfit is quadratic
    in a strength whose effect is linear, so there the vertex is the minimum itself). The
    budget is Brent's (``max_evals`` simulations); the best simulated strength is kept."""
    out = StrengthCalibration(candidate, start)
    lo, hi = bracket(candidate, start)
    grid = [float(start)]
    if max_evals > 2 and hi > lo:
        span = hi - lo
        grid += [float(x) for x in np.linspace(lo, hi, max_evals - 2)
                 if abs(x - start) > 1e-6 * span]
    out.iterations += list(zip(grid, misfits(grid), strict=True))
    if len(grid) < 3 or len(out.iterations) >= max_evals:
        return out
    pts = sorted(out.iterations)
    i = min(max(int(np.argmin([c for _, c in pts])), 1), len(pts) - 2)
    (x0, y0), (x1, y1), (x2, y2) = pts[i - 1], pts[i], pts[i + 1]
    den = (x1 - x0) * (y1 - y2) - (x1 - x2) * (y1 - y0)
    if den == 0:
        return out
    vertex = x1 - 0.5 * ((x1 - x0) ** 2 * (y1 - y2) - (x1 - x2) ** 2 * (y1 - y0)) / den
    vertex = float(min(max(vertex, lo), hi))
    if not np.isfinite(vertex) or min(abs(vertex - x) for x, _ in pts) <= 1e-6 * (hi - lo):
        return out
    out.iterations += list(zip([vertex], misfits([vertex]), strict=True))
    return out
