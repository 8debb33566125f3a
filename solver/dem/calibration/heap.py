"""Heap profile and angle of repose from the final sphere positions.

The profile is the heap's top surface: in rings of equal width around the heap's centre
(its centre of mass in x-y), the highest sphere top z + r. The angle is that of the flank
between 80 % and 20 % of the summit height: rise 0.6 H over the radial run between the two
crossings of the outward envelope. That leaves out the rounded top and the skirt of loose
pieces at the foot, and still gives a number (near 90 deg) for a cohesive heap that stands
as a cliff, where a line fit over a single ring would have nothing to fit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from solver.errors import SimulationError

FLANK = (0.2, 0.8)
"""Fractions of the summit height bounding the flank."""


@dataclass(frozen=True)
class HeapProfile:
    radius: NDArray[np.float64]  # ring centres, m
    height: NDArray[np.float64]  # top surface, m (NaN for an empty ring)
    angle_deg: float
    flank: tuple[float, float]  # radii where the flank is at 80 % and 20 % height, m


def heap_profile(xyz: NDArray[np.float64], radii: NDArray[np.float64], floor_z: float,
                 ring_width: float) -> HeapProfile:
    centre = xyz[:, :2].mean(axis=0)
    r = np.hypot(xyz[:, 0] - centre[0], xyz[:, 1] - centre[1])
    top = xyz[:, 2] + radii - floor_z
    rings = math.ceil(float(r.max()) / ring_width) + 1
    idx = np.minimum((r / ring_width).astype(int), rings - 1)
    height = np.full(rings, np.nan)
    for k in range(rings):
        sel = top[idx == k]
        if len(sel):
            height[k] = float(sel.max())
    mids = np.asarray((np.arange(rings) + 0.5) * ring_width, dtype=np.float64)
    summit = float(np.nanmax(height))
    # outward envelope (highest surface at or beyond each radius): monotone, so each height
    # is crossed once; empty rings inside the heap take the envelope's value
    filled = np.where(np.isfinite(height), height, 0.0)
    envelope = np.maximum.accumulate(filled[::-1])[::-1]
    r_hi = _crossing(mids, envelope, FLANK[1] * summit)
    r_lo = _crossing(mids, envelope, FLANK[0] * summit)
    if r_hi is None or r_lo is None:
        raise SimulationError("the heap has no flank to measure", field="repose",
                              hint="pour more pieces")
    run = max(r_lo - r_hi, 0.5 * ring_width)  # a standing cliff: at most one ring wide
    angle = math.degrees(math.atan((FLANK[1] - FLANK[0]) * summit / run))
    return HeapProfile(radius=mids, height=height, angle_deg=angle, flank=(r_hi, r_lo))


def mean_profile(profiles: list[HeapProfile]) -> tuple[NDArray[np.float64],
                                                        NDArray[np.float64]]:
    """Ring radii and the heaps' mean top surface, ring by ring (rings of one width from each
    heap's own centre, so ring k is the same radius in all; NaN where no heap has a sphere)."""
    longest = max(profiles, key=lambda p: len(p.radius))
    heights = np.full((len(profiles), len(longest.radius)), np.nan)
    for k, p in enumerate(profiles):
        heights[k, :len(p.height)] = p.height
    seen = np.isfinite(heights)
    counts = seen.sum(axis=0)
    total = np.where(seen, heights, 0.0).sum(axis=0)
    return longest.radius, np.where(counts > 0, total / np.maximum(counts, 1), np.nan)


def _crossing(r: NDArray[np.float64], h: NDArray[np.float64], level: float) -> float | None:
    """Radius where the non-increasing h first falls below ``level`` (linear between rings)."""
    below = np.nonzero(h < level)[0]
    if not len(below) or below[0] == 0:
        return None
    k = int(below[0])
    h0, h1 = float(h[k - 1]), float(h[k])
    return float(r[k - 1] + (h0 - level) / (h0 - h1) * (r[k] - r[k - 1]))
