"""Which surrogate each response gets: the quadratic or the Gaussian process, by which
predicts left-out runs better.

A practitioner fits the second-order model first and looks at its prediction error; a
response that is a noisy bowl is best described by it, one that is not (several optima, a
sharp valley) by a GP. The rule here is that comparison, made on every refit: the
leave-one-out errors of the least-squares quadratic (PRESS residuals of the project's one
fit, once there are two runs more than its terms) against those of the GP
(``GaussianProcess.loo_residuals``), with the one-standard-error rule of cross-validation
(Hastie, Tibshirani & Friedman, *Elements of Statistical Learning*, 7.10): the simpler model,
the quadratic, unless the GP's mean squared error is lower by more than its own standard
error. Without it a GP that threads short length scales through the noise of a bowl wins by
a hair and puts spikes at the luckiest runs, which the optimiser then recommends. The same
rule for every response and every study: nothing is tuned per problem.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from solver.adaptive.gp import GaussianProcess, press_residuals
from solver.adaptive.posterior import Posterior
from solver.adaptive.quadratic import QuadraticPosterior
from solver.rsm.terms import model_matrix, model_terms


def quadratic_preferred(quad: NDArray[np.float64], gp: NDArray[np.float64]) -> bool:
    """The one-standard-error rule on two sets of leave-one-out residuals."""
    q2, g2 = np.asarray(quad, dtype=float) ** 2, np.asarray(gp, dtype=float) ** 2
    if not np.all(np.isfinite(q2)):
        return False
    se = float(np.std(g2, ddof=1)) / math.sqrt(len(g2)) if len(g2) > 1 else 0.0
    return float(np.mean(q2)) <= float(np.mean(g2)) + se


def fit_response(name: str, x_coded: NDArray[np.float64], y: NDArray[np.float64], *,
                 seed: int = 0) -> Posterior:
    x = np.atleast_2d(np.asarray(x_coded, dtype=float))
    y = np.asarray(y, dtype=float)
    gp = GaussianProcess.fit(name, x, y, seed=seed)
    terms = tuple(model_terms(x.shape[1], "quadratic"))
    if len(y) < len(terms) + 2:
        return gp
    if quadratic_preferred(press_residuals(model_matrix(x, terms), y), gp.loo_residuals(x, y)):
        return QuadraticPosterior.fit_to(name, x, y, terms)
    return gp
