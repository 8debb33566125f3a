"""The quadratic and the Gaussian process of one response, averaged by a weight.

Where leave-one-out cannot tell the two apart (12-17 runs of a noisy bowl, or grid points
that make a multimodal function look like one), a hard pick follows the noise: a run more
or less flips it, and the recommendation jumps with it. The mixture of the two posteriors
with the stacking weight of ``solver.adaptive.choice`` moves smoothly between them instead.
Its mean is the weighted mean; its variance the mixture's (each component's variance plus
the spread of the two means), so the acquisition sees where the two disagree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from solver.adaptive.gp import GaussianProcess
from solver.adaptive.posterior import normal_interval
from solver.adaptive.quadratic import QuadraticPosterior
from solver.optimize.surrogate import IntervalKind


@dataclass(frozen=True)
class AveragedPosterior:
    name: str
    quadratic: QuadraticPosterior
    gp: GaussianProcess
    weight: float  # the quadratic's, in [0, 1]

    kind = "average"

    @property
    def noise_variance(self) -> float:
        w = self.weight
        return w * self.quadratic.noise_variance + (1.0 - w) * self.gp.noise_variance

    def mean_sd(self, x_coded: NDArray[np.float64]
                ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        w = self.weight
        mq, sq = self.quadratic.mean_sd(x_coded)
        mg, sg = self.gp.mean_sd(x_coded)
        mean = w * mq + (1.0 - w) * mg
        var = w * (sq**2 + (mq - mean) ** 2) + (1.0 - w) * (sg**2 + (mg - mean) ** 2)
        return mean, np.sqrt(np.maximum(var, 1e-18))

    def predict(self, x_coded: NDArray[np.float64]) -> NDArray[np.float64]:
        w = self.weight
        return w * self.quadratic.predict(x_coded) + (1.0 - w) * self.gp.predict(x_coded)

    def conditioned(self, x_coded: NDArray[np.float64], y: NDArray[np.float64]
                    ) -> AveragedPosterior:
        return AveragedPosterior(self.name, self.quadratic.conditioned(x_coded, y),
                                 self.gp.conditioned(x_coded, y), self.weight)

    def interval(self, x_coded: NDArray[np.float64], *, kind: IntervalKind = "prediction",
                 confidence: float = 0.95, m: int = 1
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return normal_interval(self, x_coded, kind, confidence, m)
