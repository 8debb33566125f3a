"""Fragments: the connected pieces of each straw that its remaining bonds hold together.

Broken bonds are gone for good (the bond style never re-forms one), so the pieces at the
end of a run follow from the straw's initial chain and the list of break events alone:
sphere k and k+1 of a stem stay in one piece unless their bond broke. A fragment's length
is its material length along the straw (spheres x spacing), not its end-to-end distance,
because a bent piece is no longer than the straw it is made of.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from itertools import pairwise

import numpy as np
from numpy.typing import NDArray

from solver.errors import SimulationError


@dataclass(frozen=True)
class Fragment:
    straw: int  # 1-based molecule id
    first: int  # 0-based index of its first sphere in the straw
    spheres: int
    length_m: float
    mass_kg: float

    def atom_ids(self, spheres_per_straw: int) -> NDArray[np.int64]:
        base = (self.straw - 1) * spheres_per_straw + 1
        return np.arange(base + self.first, base + self.first + self.spheres, dtype=np.int64)


def broken_links(breaks: Iterable[tuple[int, int]], spheres_per_straw: int,
                 straws: int) -> set[tuple[int, int]]:
    """(straw, k) for every broken bond between sphere k and k+1 of a straw (0-based k)."""
    out: set[tuple[int, int]] = set()
    for a, b in breaks:
        lo, hi = min(a, b), max(a, b)
        straw, k = divmod(lo - 1, spheres_per_straw)
        if hi != lo + 1 or k == spheres_per_straw - 1 or not 0 <= straw < straws:
            raise SimulationError(f"bond {a}-{b} is not a bond of any straw chain",
                                  field="post.bond_breaks", retryable=False)
        out.add((straw + 1, k))
    return out


def fragments(straws: int, spheres_per_straw: int, spacing_m: float, sphere_mass_kg: float,
              links: set[tuple[int, int]]) -> list[Fragment]:
    """Every fragment of every straw, in straw order, from the first sphere on."""
    out: list[Fragment] = []
    for straw in range(1, straws + 1):
        cuts = sorted(k for s, k in links if s == straw)
        start = 0
        for end in [*(k + 1 for k in cuts), spheres_per_straw]:
            n = end - start
            out.append(Fragment(straw=straw, first=start, spheres=n, length_m=n * spacing_m,
                                mass_kg=n * sphere_mass_kg))
            start = end
    return out


def strikes(breaks: Iterable[tuple[int, float]], gap_s: float) -> dict[int, int]:
    """Per straw (1-based), how many separate events broke its bonds: breaks of one straw
    closer than ``gap_s`` to the one before are one event.

    Why: a blade that strikes a coarse sphere tears it from both neighbours within a fraction
    of a millisecond, two or more breaks of one hit; the hits, not the breaks, are what a
    faster rotor should multiply. With ``gap_s`` below the interval between two blades of one
    row passing the same place, two hits are never merged by this count."""
    times: dict[int, list[float]] = {}
    for straw, t in breaks:
        times.setdefault(straw, []).append(t)
    out: dict[int, int] = {}
    for straw, ts in times.items():
        ts.sort()
        out[straw] = 1 + sum(1 for a, b in pairwise(ts) if b - a > gap_s)
    return out


def length_histogram(frags: Iterable[Fragment], edges_mm: NDArray[np.float64]
                     ) -> NDArray[np.float64]:
    """Mass fraction of straw in each length bin (edges in mm, last bin open)."""
    items = list(frags)
    mass = np.array([f.mass_kg for f in items])
    length = np.array([f.length_m * 1000.0 for f in items])
    if mass.sum() <= 0.0:
        return np.zeros(len(edges_mm))
    idx = np.clip(np.searchsorted(edges_mm, length, side="right") - 1, 0, len(edges_mm) - 1)
    return np.bincount(idx, weights=mass, minlength=len(edges_mm)) / mass.sum()
