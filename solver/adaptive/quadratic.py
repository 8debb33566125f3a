"""The least-squares quadratic as a posterior, for the adaptive loop.

Where a response really is a smooth bowl or ridge observed with noise (the usual case of a
response surface, and the reference study's own models), the second-order polynomial is the
better surrogate: ten coefficients in three factors use every run, where a Gaussian process
spends them on a length scale and a noise level per response. The fit is the project's one
least-squares fit (``solver.rsm.fit.fit_terms``); the posterior of the mean at x is the
usual one of a linear model, mean f(x)'b and variance s^2 f(x)'(X'X)^-1 f(x), with s^2 the
residual mean square.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from solver.adaptive.posterior import normal_interval
from solver.optimize.surrogate import IntervalKind
from solver.rsm.fit import TermFit, fit_terms
from solver.rsm.terms import Term


@dataclass(frozen=True)
class QuadraticPosterior:
    name: str
    fit: TermFit
    sigma2: float  # residual mean square, kept when conditioned on believed points

    kind = "quadratic"

    @classmethod
    def fit_to(cls, name: str, x_coded: NDArray[np.float64], y: NDArray[np.float64],
               terms: tuple[Term, ...]) -> QuadraticPosterior:
        f = fit_terms(x_coded, y, terms)
        mse = f.ls.mse
        return cls(name, f, float(mse) if np.isfinite(mse) else 0.0)

    @property
    def noise_variance(self) -> float:
        return self.sigma2

    def mean_sd(self, x_coded: NDArray[np.float64]
                ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        rows = self.fit.rows(np.atleast_2d(np.asarray(x_coded, dtype=float)))
        mean = rows @ self.fit.ls.coef
        var = self.sigma2 * np.einsum("ij,jk,ik->i", rows, self.fit.ls.cov_unscaled, rows)
        return np.asarray(mean, dtype=float), np.sqrt(np.maximum(var, 1e-18))

    def predict(self, x_coded: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.mean_sd(x_coded)[0]

    def conditioned(self, x_coded: NDArray[np.float64], y: NDArray[np.float64]
                    ) -> QuadraticPosterior:
        f = fit_terms(x_coded, y, self.fit.terms)
        return QuadraticPosterior(self.name, f, self.sigma2)

    def interval(self, x_coded: NDArray[np.float64], *, kind: IntervalKind = "prediction",
                 confidence: float = 0.95, m: int = 1
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return normal_interval(self, x_coded, kind, confidence, m)
