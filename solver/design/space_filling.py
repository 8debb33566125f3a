"""The first batch of an adaptive study: a Latin hypercube or a small two-level factorial.

The Latin hypercube is scipy's, with its centred-discrepancy optimisation, scaled to the
coded box [-1, 1]^k and seeded from the design's seed, so the same study always starts from
the same points (a restarted service must ask for the runs it already queued, not new ones).
"""

from __future__ import annotations

import numpy as np

from solver.design.factorial import two_level
from solver.design.points import BasePoints, repeat_kind
from solver.study.adaptive_options import InitialDesign, InitialKind, initial_runs


def latin_hypercube(k: int, n: int, *, seed: int) -> np.ndarray:
    """``n`` points in [-1, 1]^k, one per stratum of every factor."""
    from scipy.stats import qmc  # here: scipy.stats costs a second of every command's start

    sampler = qmc.LatinHypercube(d=k, optimization="random-cd", rng=np.random.default_rng(seed))
    return np.asarray(2.0 * sampler.random(n) - 1.0, dtype=float)


def initial_points(initial: InitialDesign | None, k: int, *, seed: int) -> BasePoints:
    """The adaptive study's initial design, in coded units."""
    init = initial or InitialDesign()
    if init.type is InitialKind.factorial:
        return two_level(k, center_points=init.center_points, blocks=1)
    n = initial_runs(init, k)
    coded = latin_hypercube(k, n, seed=seed)
    return BasePoints(
        coded=coded,
        point_type=repeat_kind("space_filling", n),
        block=np.ones(n, dtype=np.int64),
        notes=(f"adaptive study: initial Latin hypercube of {n} runs (seed {seed}); later "
               "runs are chosen by the surrogate-guided loop",),
    )
