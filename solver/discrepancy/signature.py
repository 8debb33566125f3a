"""A candidate's signature: the change its strength makes to the stacked responses, and the
strength that best explains the residuals.

The signature is simulated at a few strengths (its trial strengths) and interpolated
piecewise linearly through (0, 0), extrapolated along the end segments, so a non-linear
effect is followed as far as it was simulated. The weighted misfit
chi2(s) = sum((e - g(s))^2 / var) is quadratic in s on each segment; its minimum over the
allowed range is exact, no search.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Signature:
    """``deltas[i]`` is the stacked change at ``strengths[i]`` (0 included, sorted)."""

    strengths: NDArray[np.float64]
    deltas: NDArray[np.float64]  # (m, n)

    @classmethod
    def from_runs(cls, strengths: list[float], deltas: list[NDArray[np.float64]]
                  ) -> Signature:
        s = np.array([0.0, *strengths])
        d = np.vstack([np.zeros_like(deltas[0]), *deltas])
        order = np.argsort(s)
        return cls(s[order], d[order])

    def at(self, s: float) -> NDArray[np.float64]:
        i = int(np.clip(np.searchsorted(self.strengths, s) - 1, 0, len(self.strengths) - 2))
        a, b = self.strengths[i], self.strengths[i + 1]
        t = (s - a) / (b - a)
        out: NDArray[np.float64] = self.deltas[i] + t * (self.deltas[i + 1] - self.deltas[i])
        return out


def fit_strength(sig: Signature, e: NDArray[np.float64], var: NDArray[np.float64],
                 low: float, high: float) -> tuple[float, float]:
    """(strength, chi2) minimising the weighted misfit over ``low..high``."""
    w = 1.0 / var
    s = sig.strengths
    best = (0.0, float(np.sum(w * e ** 2)))
    for i in range(len(s) - 1):
        a, b = s[i], s[i + 1]
        lo = low if i == 0 else a  # the end segments extend to the range's ends
        hi = high if i == len(s) - 2 else b
        lo, hi = max(lo, low), min(hi, high)
        if lo > hi:
            continue
        g0, d = sig.deltas[i], (sig.deltas[i + 1] - sig.deltas[i]) / (b - a)
        dd = float(np.sum(w * d * d))
        x = a + (float(np.sum(w * d * (e - g0))) / dd if dd > 0 else 0.0)
        for cand in (float(np.clip(x, lo, hi)), lo, hi):
            chi2 = float(np.sum(w * (e - g0 - (cand - a) * d) ** 2))
            if chi2 < best[1]:
                best = (cand, chi2)
    return best
