"""Residuals of measurement against simulation at the measured settings, with variances.

One definition of "the gap" for every step: residual = measured mean - simulated mean
(positive where the simulation falls short), variance sigma_m^2 / n_trials +
sigma_s^2 / n_seeds (solver/discrepancy/noise.py). Stacked over responses, each
standardised by its own variance, they are what detection, naming and calibration fit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from solver.discrepancy.measured import Measured
from solver.discrepancy.noise import Noise, residual_variance, seed_scatter
from solver.discrepancy.simulator import Runs


@dataclass(frozen=True)
class ResponseResiduals:
    """One response's residuals at the settings where it was measured."""

    response: str
    groups: NDArray[np.int64]  # indices into the measured settings
    measured: NDArray[np.float64]
    n_trials: NDArray[np.int64]
    simulated: NDArray[np.float64]
    residual: NDArray[np.float64]
    variance: NDArray[np.float64]
    df: float  # degrees of freedom of the variance estimate (inf when known)
    measurement: Noise
    seeds: Noise

    @property
    def n(self) -> int:
        return int(self.residual.size)


def response_residuals(measured: Measured, runs: Runs, noise: Mapping[str, Noise],
                       scatter: Mapping[str, Noise] | None = None
                       ) -> dict[str, ResponseResiduals]:
    """Residuals per measured response. ``runs`` holds the simulation at the measured
    settings (settings x seeds); ``scatter`` the seed scatter to use (default: from
    ``runs`` itself, which must then have two seeds or more to show any)."""
    out: dict[str, ResponseResiduals] = {}
    for name in measured.responses():
        counts = measured.counts(name)
        groups = np.flatnonzero(counts > 0)
        sim = runs[name][groups]
        s = scatter[name] if scatter is not None else seed_scatter(runs[name])
        var, df = residual_variance(noise[name], counts[groups], s, sim.shape[1])
        m = measured.means(name)[groups]
        mu = sim.mean(axis=1)
        out[name] = ResponseResiduals(name, groups, m, counts[groups], mu, m - mu, var, df,
                                      noise[name], s)
    return out


def stack(res: Mapping[str, ResponseResiduals]) -> tuple[NDArray[np.float64],
                                                          NDArray[np.float64], float]:
    """All responses' residuals as one vector, their variances, the smallest df."""
    e = np.concatenate([r.residual for r in res.values()])
    v = np.concatenate([r.variance for r in res.values()])
    df = min((r.df for r in res.values()), default=math.inf)
    return e, v, df


def stack_runs(res: Mapping[str, ResponseResiduals], runs: Runs) -> NDArray[np.float64]:
    """Simulated means in the order :func:`stack` uses (for signatures)."""
    return np.concatenate([runs[name][r.groups].mean(axis=1) for name, r in res.items()])
