"""A Gaussian process per response (scikit-learn), usable by the optimisers as a Surrogate.

Kernel: a constant times an anisotropic Matern 5/2 (one length scale per factor, so a
factor that barely matters gets a long scale) plus white noise, because DEM responses are
noisy (replicates at the centre differ) and an interpolating GP would chase that noise. The
targets are standardised (``normalize_y``), so the kernel's bounds mean the same for a
chopping rate in % and a torque in N m. Hyperparameters by maximum marginal likelihood with
seeded restarts: the same runs always give the same model.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import linalg, stats
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

from solver.adaptive.posterior import normal_interval
from solver.optimize.surrogate import IntervalKind
from solver.rsm.terms import Term, model_matrix, model_terms

LENGTH_BOUNDS = (0.05, 50.0)  # coded units: from a tenth of a half-range to nearly flat
NOISE_BOUNDS = (1e-6, 1.0)  # fraction of the standardised variance


def _kernel(k: int) -> object:
    return (ConstantKernel(1.0, (1e-2, 1e2))
            * Matern(length_scale=np.full(k, 0.8), length_scale_bounds=LENGTH_BOUNDS, nu=2.5)
            + WhiteKernel(1e-2, NOISE_BOUNDS))


def press_residuals(f: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    """Leave-one-out residuals of a least-squares fit, e_i / (1 - h_ii), closed form; inf
    where a run has leverage 1 (nothing else predicts it)."""
    q, _ = np.linalg.qr(f)
    h = np.sum(q**2, axis=1)
    e = y - q @ (q.T @ y)
    if np.any(h > 1 - 1e-9):
        return np.full(len(y), np.inf)
    return np.asarray(e / (1.0 - h), dtype=float)


def press_logpdf(f: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    """Leave-one-out log predictive density of each run under a least-squares fit: the
    fit without run i predicts it as Student's t on n - p - 1 degrees of freedom, centred
    at y_i - e_i / (1 - h_ii) with scale s_(i) / sqrt(1 - h_ii), s_(i)^2 the residual mean
    square without the run. Unlike PRESS it charges a fit that is unsure of its own noise
    (few residual degrees of freedom: heavy tails), so it can be set against a GP's
    leave-one-out density on equal terms. -inf where a run has leverage 1 or there is no
    residual degree of freedom left without it."""
    n, p = f.shape
    q, _ = np.linalg.qr(f)
    h = np.sum(q**2, axis=1)
    e = y - q @ (q.T @ y)
    df = n - p - 1
    if df < 1 or np.any(h > 1 - 1e-9):
        return np.full(n, -np.inf)
    sse = float(e @ e)
    s2_i = np.maximum((sse - e**2 / (1.0 - h)) / df, 1e-300)
    scale = np.sqrt(s2_i / (1.0 - h))
    return np.asarray(stats.t.logpdf(e / (1.0 - h), df, scale=scale), dtype=float)


def press(f: NDArray[np.float64], y: NDArray[np.float64]) -> float:
    """Leave-one-out squared error of a least-squares fit (PRESS)."""
    return float(np.sum(press_residuals(f, y) ** 2))


def trend_terms(x: NDArray[np.float64], y: NDArray[np.float64]) -> list[Term]:
    """The polynomial trend the GP models the departures from: of the mean, the linear and
    the quadratic model (each only with two runs more than its terms), the one that
    predicts left-out runs best (smallest PRESS). Response surfaces of machines are mostly
    smooth and bowl- or ridge-shaped, and a zero-mean GP reverts to the mean away from the
    runs, which hides an optimum on the boundary of the box; the trend carries the shape
    there and the GP the rest. A function that is no bowl (a multimodal test function)
    shows it in PRESS and keeps a lower trend."""
    k = x.shape[1]
    best: tuple[float, list[Term]] | None = None
    for order in ("mean", "linear", "quadratic"):
        terms = model_terms(k, order)
        if len(y) < len(terms) + 2:
            break
        score = press(model_matrix(x, terms), y)
        if best is None or score < best[0]:
            best = (score, terms)
    return best[1] if best is not None else model_terms(k, "mean")


def _chol_solve(chol: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.asarray(linalg.cho_solve((chol, True), b), dtype=float)


@dataclass(frozen=True)
class GaussianProcess:
    """A fitted GP of one response; inputs in coded units, outputs in the response's."""

    name: str
    regressor: GaussianProcessRegressor
    terms: tuple[Term, ...]
    beta: NDArray[np.float64]

    kind = "gp"

    @classmethod
    def fit(cls, name: str, x_coded: NDArray[np.float64], y: NDArray[np.float64], *,
            seed: int = 0, restarts: int = 1) -> GaussianProcess:
        x = np.atleast_2d(np.asarray(x_coded, dtype=float))
        y = np.asarray(y, dtype=float)
        terms = tuple(trend_terms(x, y))
        f = model_matrix(x, terms)
        beta = np.asarray(np.linalg.lstsq(f, y, rcond=None)[0], dtype=np.float64)
        gp = GaussianProcessRegressor(kernel=_kernel(x.shape[1]), normalize_y=True,
                                      n_restarts_optimizer=restarts, random_state=seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            gp.fit(x, y - f @ beta)
        return cls(name, gp, terms, beta)

    def _trend(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(model_matrix(x, self.terms) @ self.beta, dtype=float)

    def conditioned(self, x_coded: NDArray[np.float64], y: NDArray[np.float64]
                    ) -> GaussianProcess:
        """The same trend and kernel (nothing re-estimated) conditioned on other data: the
        "kriging believer" step of a batch, cheap because nothing is optimised."""
        x = np.atleast_2d(np.asarray(x_coded, dtype=float))
        gp = GaussianProcessRegressor(kernel=self.regressor.kernel_, normalize_y=True,
                                      optimizer=None)
        gp.fit(x, np.asarray(y, dtype=float) - self._trend(x))
        return GaussianProcess(self.name, gp, self.terms, self.beta)

    def loo_residuals(self, x_coded: NDArray[np.float64], y: NDArray[np.float64]
                      ) -> NDArray[np.float64]:
        """Leave-one-out residuals: each run predicted from the others, the trend
        refitted without it, the kernel's hyperparameters kept (re-estimating them n times
        would cost n fits for a small correction). Comparable with the PRESS of a
        least-squares fit's PRESS residuals, which is what ``solver.adaptive.choice`` does."""
        x = np.atleast_2d(np.asarray(x_coded, dtype=float))
        y = np.asarray(y, dtype=float)
        f = model_matrix(x, self.terms)
        out = np.empty(len(y))
        for i in range(len(y)):
            keep = np.arange(len(y)) != i
            beta = np.linalg.lstsq(f[keep], y[keep], rcond=None)[0]
            gp = GaussianProcessRegressor(kernel=self.regressor.kernel_, normalize_y=True,
                                          optimizer=None)
            gp.fit(x[keep], y[keep] - f[keep] @ beta)
            pred = float(gp.predict(x[i:i + 1])[0] + f[i] @ beta)
            out[i] = y[i] - pred
        return out

    def loo_logpdf(self, x_coded: NDArray[np.float64], y: NDArray[np.float64]
                   ) -> NDArray[np.float64]:
        """Leave-one-out log predictive density of each run, kernel kept: universal
        kriging without the run (the trend's coefficients by generalised least squares
        and their uncertainty in the variance, so a GP on a quadratic trend pays for the
        trend's ten coefficients as the least-squares quadratic does in
        ``press_logpdf``), Gaussian, noise included."""
        x = np.atleast_2d(np.asarray(x_coded, dtype=float))
        y = np.asarray(y, dtype=float)
        kernel = self.regressor.kernel_
        scale2 = float(np.asarray(self.regressor._y_train_std).ravel()[0]) ** 2
        cov = scale2 * np.asarray(kernel(x), dtype=float)  # white noise on the diagonal
        prior = scale2 * np.asarray(kernel.diag(x), dtype=float)
        white = self.noise_variance
        f = model_matrix(x, self.terms)
        out = np.empty(len(y))
        for i in range(len(y)):
            keep = np.arange(len(y)) != i
            chol = np.linalg.cholesky(cov[np.ix_(keep, keep)])
            kinv_f = _chol_solve(chol, f[keep])
            kinv_y = _chol_solve(chol, y[keep])
            kx = cov[keep, i]  # cross-covariance: no white noise between distinct runs
            kinv_k = _chol_solve(chol, kx)
            gram = f[keep].T @ kinv_f
            try:
                gram_inv = np.linalg.inv(gram)
            except np.linalg.LinAlgError:
                out[i] = -np.inf
                continue
            beta = gram_inv @ (f[keep].T @ kinv_y)
            mean = f[i] @ beta + kinv_k @ (y[keep] - f[keep] @ beta)
            u = f[i] - f[keep].T @ kinv_k
            var = prior[i] - kx @ kinv_k + u @ gram_inv @ u
            var = max(float(var), white, 1e-300)
            out[i] = float(stats.norm.logpdf(y[i], mean, np.sqrt(var)))
        return out

    def mean_sd(self, x_coded: NDArray[np.float64]
                ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Posterior mean and standard deviation of the *mean* response (noise excluded)."""
        x = np.atleast_2d(np.asarray(x_coded, dtype=float))
        mean, sd = self.regressor.predict(x, return_std=True)
        noise = self.noise_variance
        var = np.maximum(np.asarray(sd, dtype=float) ** 2 - noise, 1e-18)
        return np.asarray(mean, dtype=float) + self._trend(x), np.sqrt(var)

    @property
    def noise_variance(self) -> float:
        """The white-noise variance in the response's units squared."""
        kernel = self.regressor.kernel_
        white = float(kernel.k2.noise_level)
        scale = float(np.asarray(self.regressor._y_train_std).ravel()[0])
        return white * scale**2

    def predict(self, x_coded: NDArray[np.float64]) -> NDArray[np.float64]:
        x = np.atleast_2d(np.asarray(x_coded, dtype=float))
        return np.asarray(self.regressor.predict(x), dtype=float) + self._trend(x)

    def interval(self, x_coded: NDArray[np.float64], *, kind: IntervalKind = "prediction",
                 confidence: float = 0.95, m: int = 1
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return normal_interval(self, x_coded, kind, confidence, m)
