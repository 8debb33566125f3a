"""Which surrogate each response gets: the quadratic, the Gaussian process, or the two
averaged.

A study uses two rules (``DEFAULT_RULE`` for the surrogates that place the next runs,
``DEFAULT_OPTIMUM_RULE`` for those its optimum is found on); the others exist to be
measured (``bench.adaptive --choice/--optimum-choice``, docs/adaptive.md).

A practitioner fits the second-order model first and looks at its prediction error; a
response that is a noisy bowl is best described by it, one that is not (several optima, a
sharp valley) by a GP. The rules here make that comparison on every refit, once there are
two runs more than the quadratic's terms; the same rule for every response and every
study, nothing tuned per problem:

- ``one_se``: the leave-one-out errors of the least-squares quadratic (PRESS residuals of
  the project's one fit) against those of the GP (``GaussianProcess.loo_residuals``), with
  the one-standard-error rule of cross-validation (Hastie, Tibshirani & Friedman, *Elements
  of Statistical Learning*, 7.10): the quadratic unless the GP's mean squared error is
  lower by more than its own standard error. Squared errors ignore how sure each model is:
  a GP that threads short length scales through the noise of a bowl predicts left-out
  runs from its trend, as the quadratic does, and ties with it.
- ``density``: the leave-one-out log predictive densities (``press_logpdf``: Student's t of
  the least-squares fit; ``GaussianProcess.loo_logpdf``: universal kriging), compared run by
  run (paired): the quadratic unless the GP's mean log density is higher by more than the
  standard error of the paired differences.
- ``lof``: the lack-of-fit test of ``solver.adaptive.lack_of_fit``: the quadratic unless
  its residuals carry spatial structure, twice the REML log-likelihood gain of a Matern
  process over independent noise above the 95 % point of chi-squared on k + 1 degrees of
  freedom (the process's variance and k length scales; the textbook level, not tuned),
  once the residuals have k + 2 degrees of freedom (more than the process has parameters,
  which could otherwise fit them whatever they are); before that ``one_se``. ``lof25``:
  the same test at the 25 % level (the GP on weaker evidence of structure: a missed
  multimodal response costs far more than a missed bowl; the level was chosen after the
  5 % level lost two hartmann3 seeds of 16, docs/adaptive.md).
  Leave-one-out cannot make this call with 12-17 runs in three factors: leaving out a run
  of leverage near 1 sends the quadratic far off, so its PRESS is inflated where the
  quadratic is right, while a GP's noise estimate from so few runs is near zero (it
  interpolates the noise) and its leave-one-out density looks sharp.
- ``stack``: the two averaged (``AveragedPosterior``) with the stacking weight of Yao,
  Vehtari, Simpson & Gelman (2018, *Bayesian Analysis* 13: 917): the w in [0, 1] that
  maximises sum_i log(w p_quad(y_i | y_-i) + (1 - w) p_gp(y_i | y_-i)), the same
  leave-one-out densities. No pick on noise: a tie gives a mixture, not a coin toss.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy import stats
from scipy.optimize import minimize_scalar

from solver.adaptive.averaged import AveragedPosterior
from solver.adaptive.gp import GaussianProcess, press_logpdf, press_residuals
from solver.adaptive.lack_of_fit import likelihood_ratio
from solver.adaptive.posterior import Posterior
from solver.adaptive.quadratic import QuadraticPosterior
from solver.rsm.terms import model_matrix, model_terms

Rule = Literal["one_se", "density", "lof", "lof25", "stack"]
RULES: tuple[Rule, ...] = ("one_se", "density", "lof", "lof25", "stack")
LOF_LEVELS: dict[str, float] = {"lof": 0.95, "lof25": 0.75}  # 1 - the test's level
DEFAULT_RULE: Rule = "one_se"  # the surrogates that place the next runs
DEFAULT_OPTIMUM_RULE: Rule = "lof25"  # those the optimum is found on (docs/adaptive.md)
WEIGHT_FLOOR = 1e-3  # a stacking weight below this (or above 1 - it) is a pick


def quadratic_preferred(quad: NDArray[np.float64], gp: NDArray[np.float64]) -> bool:
    """The one-standard-error rule on two sets of leave-one-out residuals."""
    q2, g2 = np.asarray(quad, dtype=float) ** 2, np.asarray(gp, dtype=float) ** 2
    if not np.all(np.isfinite(q2)):
        return False
    se = float(np.std(g2, ddof=1)) / math.sqrt(len(g2)) if len(g2) > 1 else 0.0
    return float(np.mean(q2)) <= float(np.mean(g2)) + se


def quadratic_preferred_by_density(quad: NDArray[np.float64], gp: NDArray[np.float64]
                                   ) -> bool:
    """The quadratic unless the GP's leave-one-out log densities beat it, run by run, by
    more than the standard error of the mean difference."""
    lq, lg = np.asarray(quad, dtype=float), np.asarray(gp, dtype=float)
    if not np.all(np.isfinite(lq)):
        return False
    diff = lg - lq
    se = float(np.std(diff, ddof=1)) / math.sqrt(len(diff)) if len(diff) > 1 else 0.0
    return float(np.mean(diff)) <= se


def stacking_weight(quad: NDArray[np.float64], gp: NDArray[np.float64]) -> float:
    """The quadratic's weight in the mixture that maximises the sum of leave-one-out log
    densities (a concave function of w on [0, 1])."""
    lq, lg = np.asarray(quad, dtype=float), np.asarray(gp, dtype=float)
    if not np.all(np.isfinite(lq)):
        return 0.0
    if not np.all(np.isfinite(lg)):
        return 1.0

    def loss(w: float) -> float:
        with np.errstate(divide="ignore"):
            return -float(np.sum(np.logaddexp(np.log(w) + lq, np.log1p(-w) + lg)))

    res = minimize_scalar(loss, bounds=(1e-9, 1.0 - 1e-9), method="bounded",
                          options={"xatol": 1e-6})
    w = float(res.x)
    return 0.0 if w < WEIGHT_FLOOR else 1.0 if w > 1.0 - WEIGHT_FLOOR else w


def fit_response(name: str, x_coded: NDArray[np.float64], y: NDArray[np.float64], *,
                 seed: int = 0, rule: Rule = DEFAULT_RULE) -> Posterior:
    x = np.atleast_2d(np.asarray(x_coded, dtype=float))
    y = np.asarray(y, dtype=float)
    gp = GaussianProcess.fit(name, x, y, seed=seed)
    terms = tuple(model_terms(x.shape[1], "quadratic"))
    if len(y) < len(terms) + 2:
        return gp
    f = model_matrix(x, terms)
    if rule in LOF_LEVELS and len(y) - len(terms) >= x.shape[1] + 2:
        critical = float(stats.chi2.ppf(LOF_LEVELS[rule], x.shape[1] + 1))
        chosen = likelihood_ratio(x, f, y, seed=seed) < critical
        return QuadraticPosterior.fit_to(name, x, y, terms) if chosen else gp
    if rule in ("one_se", *LOF_LEVELS):
        chosen = quadratic_preferred(press_residuals(f, y), gp.loo_residuals(x, y))
        return QuadraticPosterior.fit_to(name, x, y, terms) if chosen else gp
    lq, lg = press_logpdf(f, y), gp.loo_logpdf(x, y)
    if rule == "density":
        chosen = quadratic_preferred_by_density(lq, lg)
        return QuadraticPosterior.fit_to(name, x, y, terms) if chosen else gp
    w = stacking_weight(lq, lg)
    if w == 0.0:
        return gp
    quad = QuadraticPosterior.fit_to(name, x, y, terms)
    return quad if w == 1.0 else AveragedPosterior(name, quad, gp, w)
