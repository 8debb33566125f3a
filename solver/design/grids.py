"""Full factorial grids and the pairwise factorials of small Box-Behnken designs.

These are a few lines of numpy; pydoe offers them too, but importing pydoe imports
``scipy.stats`` (most of a command's start-up time), and every analysis rebuilds the
declared design to check the data against it. pydoe is kept for what is not trivial (the
incomplete-block Box-Behnken designs of 6 and 7 factors), imported only there.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray


def full_grid(levels: int, k: int) -> NDArray[np.float64]:
    """All ``levels``^k points with coded levels evenly spaced in [-1, 1], first factor
    changing fastest (Yates order for two levels)."""
    values = np.linspace(-1.0, 1.0, levels)
    rows = [tuple(reversed(p)) for p in itertools.product(range(levels), repeat=k)]
    return values[np.array(rows, dtype=np.int64).reshape(-1, k)]


def pair_factorials(k: int) -> NDArray[np.float64]:
    """A 2^2 factorial in every pair of factors (i < j, in order), the others at 0: Box &
    Behnken's design for 3 to 5 factors, before centre points."""
    out = []
    for i, j in itertools.combinations(range(k), 2):
        for a, b in itertools.product((-1.0, 1.0), repeat=2):
            row = np.zeros(k)
            row[i], row[j] = a, b
            out.append(row)
    return np.array(out)
