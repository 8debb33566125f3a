"""What the adaptive loop needs of a response model: a posterior of the mean response.

Two kinds stand behind it (``solver.adaptive.choice`` picks one per response): the Gaussian
process of ``solver.adaptive.gp`` and the least-squares quadratic of
``solver.adaptive.quadratic``. Both give the mean and the standard deviation of the *mean*
response at a point, their noise variance, and a copy conditioned on other data with
nothing re-estimated (the "kriging believer" step of a batch); the acquisition functions and
the optimisers see no difference.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from scipy import stats

from solver.optimize.surrogate import IntervalKind


class Posterior(Protocol):
    @property
    def name(self) -> str: ...

    @property
    def kind(self) -> str:
        """``gp`` or ``quadratic``: reported with the optimum."""
        ...

    @property
    def noise_variance(self) -> float: ...

    def mean_sd(self, x_coded: NDArray[np.float64]
                ) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...

    def predict(self, x_coded: NDArray[np.float64]) -> NDArray[np.float64]: ...

    def conditioned(self, x_coded: NDArray[np.float64], y: NDArray[np.float64]
                    ) -> Posterior: ...

    def interval(self, x_coded: NDArray[np.float64], *, kind: IntervalKind = "prediction",
                 confidence: float = 0.95, m: int = 1
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...


def normal_interval(model: Posterior, x_coded: NDArray[np.float64], kind: IntervalKind,
                    confidence: float, m: int
                    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Normal intervals from a posterior: of the mean (confidence) or of the mean of ``m``
    new runs (prediction, noise added); tolerance is treated as prediction."""
    mean, sd = model.mean_sd(x_coded)
    var = sd**2 if kind == "confidence" else sd**2 + model.noise_variance / max(m, 1)
    half = float(stats.norm.ppf(0.5 + confidence / 2.0)) * np.sqrt(var)
    return mean - half, mean + half
