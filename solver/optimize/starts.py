"""Start points for the multi-start search.

D of several responses is multi-modal and has flat parts, so one local search proves
nothing; spreading the starts with a space-filling sequence (seeded, so a study reruns to
the same answer) and adding the design points, where the data say the good settings are,
is what Design-Expert does too.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import NDArray

Sampler = Literal["lhs", "sobol"]


def latin_hypercube(n: int, k: int, rng: np.random.Generator) -> NDArray[np.float64]:
    """n points in [0, 1)^k, one in each of the n equal slices of every axis (McKay,
    Beckman & Conover 1979): each axis a random permutation of the slices, a uniform
    position inside each."""
    return np.column_stack([(rng.permutation(n) + rng.random(n)) / n for _ in range(k)])


def space_filling(n: int, k: int, *, seed: int, sampler: Sampler = "lhs") -> NDArray[np.float64]:
    """``n`` points in the coded box [-1, 1]^k."""
    if n <= 0:
        return np.empty((0, k))
    rng = np.random.default_rng(seed)
    if sampler == "sobol":
        from scipy.stats import qmc  # local: scipy.stats costs start-up time

        # Sobol' balance holds for powers of two; a prefix of 2^m points is still well spread.
        unit = qmc.Sobol(k, scramble=True, seed=rng).random_base2(math.ceil(math.log2(n)))[:n]
    else:
        unit = latin_hypercube(n, k, rng)
    return np.asarray(2.0 * unit - 1.0, dtype=float)


def start_points(
    n: int,
    k: int,
    *,
    seed: int,
    sampler: Sampler = "lhs",
    design_points: NDArray[np.float64] | None = None,
    extra: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    """Space-filling starts, then the design points (clipped into the box, duplicates
    removed: a Box-Behnken has five identical centre runs), then ``extra`` points."""
    parts = [space_filling(n, k, seed=seed, sampler=sampler)]
    if design_points is not None and len(design_points):
        dp = np.clip(np.atleast_2d(np.asarray(design_points, dtype=float)), -1.0, 1.0)
        parts.append(np.unique(np.round(dp, 12), axis=0))
    if extra is not None and len(extra):
        parts.append(np.atleast_2d(np.asarray(extra, dtype=float)))
    return np.vstack(parts)
