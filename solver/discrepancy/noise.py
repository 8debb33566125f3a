"""How uncertain each compared number is: measurement noise and the simulation's seed scatter.

A residual (measured mean minus simulated mean at one setting) has variance
sigma_m^2 / n_trials + sigma_s^2 / n_seeds. sigma_m comes from replicate trials (pooled
within settings) or is stated by the user; sigma_s from the spread of the simulation over
seeds. Each estimate carries its degrees of freedom (infinite when stated), so the tests
downstream use F rather than chi-square when the noise itself was estimated from a few
replicates: a plug-in variance from four degrees of freedom would otherwise cry wolf.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from solver.discrepancy.measured import Measured
from solver.errors import InputError


@dataclass(frozen=True)
class Noise:
    """A standard deviation with its degrees of freedom (``math.inf`` when stated)."""

    sd: float
    df: float
    source: str  # "replicates" | "stated" | "seeds" | "none"

    def as_dict(self) -> dict[str, object]:
        return {"sd": self.sd, "df": None if math.isinf(self.df) else self.df,
                "source": self.source}


def pooled(groups: Sequence[NDArray[np.float64]]) -> tuple[float, int]:
    """Pooled within-group standard deviation and its degrees of freedom."""
    ss = sum(float(np.sum((g - g.mean()) ** 2)) for g in groups if g.size > 1)
    df = sum(int(g.size) - 1 for g in groups if g.size > 1)
    return (math.sqrt(ss / df), df) if df > 0 else (math.nan, 0)


def measurement_noise(measured: Measured, stated: Mapping[str, float] | None
                      ) -> dict[str, Noise]:
    """Per response: the stated SD when given, else the replicates' pooled SD."""
    stated = dict(stated or {})
    unknown = sorted(set(stated) - set(measured.responses()))
    if unknown:
        raise InputError(f"noise names response(s) {unknown} the measured data lack",
                         field="noise", hint=f"one of {measured.responses()}")
    out: dict[str, Noise] = {}
    for name in measured.responses():
        if name in stated:
            sd = float(stated[name])
            if not (sd > 0 and math.isfinite(sd)):
                raise InputError(f"the stated noise of {name} must be a positive number",
                                 field=f"noise.{name}")
            out[name] = Noise(sd, math.inf, "stated")
            continue
        sd, df = pooled(measured.values[name])
        if df == 0 or not sd > 0:
            raise InputError(
                f"{name} has no replicate trials and no stated noise, so a disagreement "
                "cannot be told from measurement noise", field=f"noise.{name}",
                hint="repeat a trial at one setting, or state the noise (--noise "
                f"{name}=SD)")
        out[name] = Noise(sd, float(df), "replicates")
    return out


def seed_scatter(runs: NDArray[np.float64]) -> Noise:
    """The simulation's spread over seeds: ``runs`` is (settings, seeds)."""
    if runs.shape[1] < 2:
        return Noise(0.0, math.inf, "none")
    sd, df = pooled([row for row in runs])
    return Noise(sd if math.isfinite(sd) else 0.0, float(df) if df else math.inf, "seeds")


def residual_variance(m: Noise, n_trials: NDArray[np.int64], s: Noise, n_seeds: int
                      ) -> tuple[NDArray[np.float64], float]:
    """Variance of each residual and its Welch-Satterthwaite degrees of freedom."""
    a = m.sd ** 2 / n_trials
    b = np.full(a.shape, s.sd ** 2 / max(n_seeds, 1))
    var = a + b
    den = float(np.sum(a)) ** 2 / m.df + float(np.sum(b)) ** 2 / s.df  # x / inf is 0
    df = float(np.sum(var) ** 2 / den) if den > 0 else math.inf
    return var, df
