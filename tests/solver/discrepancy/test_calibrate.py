"""Step 3's strength calibration: the batched search (a grid, then its parabola's vertex)
finds what Brent's one-step-at-a-time search finds, in two rounds of simulations."""

from __future__ import annotations

import math

import pytest

from solver.discrepancy.calibrate import calibrate_strength, calibrate_strength_batched
from solver.discrepancy.simulator import Candidate

C = Candidate("wear", "switch", "wear.mm", 0.0, 10.0, (5.0, 10.0))


@pytest.mark.parametrize("true,start", [(6.3, 5.0), (4.1, 5.5), (2.0, 2.4), (9.7, 8.0)])
def test_batched_finds_brents_minimum_in_two_rounds(true: float, start: float) -> None:
    def misfit(s: float) -> float:  # a linear effect's misfit: quadratic in the strength
        return 3.0 + 2.5 * (s - true) ** 2

    rounds: list[list[float]] = []

    def misfits(strengths: list[float]) -> list[float]:
        rounds.append(list(strengths))
        return [misfit(s) for s in strengths]

    brent = calibrate_strength(C, start, misfit, max_evals=8)
    batched = calibrate_strength_batched(C, start, misfits, max_evals=8)
    assert len(rounds) <= 2 and sum(map(len, rounds)) <= 8
    assert rounds[0][0] == start and len(rounds[0]) == 7
    assert batched.strength == pytest.approx(brent.strength, abs=1e-3)
    assert batched.chi2 <= brent.chi2 + 1e-9
    assert batched.as_dict()["runs"] == sum(map(len, rounds))


def test_batched_keeps_the_best_simulated_and_stays_in_its_bracket() -> None:
    """A misfit that is not quadratic (a kink): the best simulated strength is kept, and
    every strength tried lies in Brent's bracket about the start."""
    def misfits(strengths: list[float]) -> list[float]:
        return [abs(s - 3.3) + 0.1 * math.sin(7 * s) for s in strengths]

    cal = calibrate_strength_batched(C, 3.0, misfits, max_evals=8)
    tried = [s for s, _ in cal.iterations]
    assert all(1.5 - 1e-9 <= s <= 4.5 + 1e-9 for s in tried)  # start +- max(1.5, 1.0)
    assert cal.chi2 == min(c for _, c in cal.iterations)
    assert len(tried) <= 8
