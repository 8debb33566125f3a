"""A fitted response-surface model, usable by the optimisers (``Surrogate``).

The model lives in the fitted scale (transformed, when a transform was fitted); everything it
hands out (predictions, interval ends) is back in the response's own units, interval ends
mapped through the inverse transform (and swapped for decreasing transforms), which keeps the
stated coverage exactly because the transform is monotone.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from solver.rsm.fit import TermFit
from solver.rsm.intervals import t_quantile, tolerance_factor
from solver.rsm.terms import Term, term_label
from solver.rsm.transform import ResponseTransform

if TYPE_CHECKING:
    from solver.optimize.surrogate import IntervalKind

DEFAULT_TOLERANCE_PROPORTION = 0.99  # Design-Expert's default population proportion
IDENTITY = ResponseTransform()


@dataclass(frozen=True)
class FittedModel:
    """Implements ``solver.optimize.surrogate.Surrogate``; inputs in coded units."""

    name: str
    unit: str
    symbols: tuple[str, ...]
    fit: TermFit
    transform: ResponseTransform = IDENTITY

    @property
    def terms(self) -> tuple[Term, ...]:
        return self.fit.terms

    @property
    def labels(self) -> list[str]:
        return [term_label(t, self.symbols) for t in self.fit.terms]

    @property
    def coefficients(self) -> NDArray[np.float64]:
        """Coded-unit coefficients of ``terms`` (fitted scale)."""
        return self.fit.term_coef

    def _rows(self, x_coded: NDArray[np.float64]) -> NDArray[np.float64]:
        x = np.atleast_2d(np.asarray(x_coded, dtype=float))
        if x.shape[1] != self.fit.k:
            raise ValueError(f"expected {self.fit.k} coded factor columns, got {x.shape[1]}")
        return self.fit.rows(x)

    def predict_fitted_scale(self, x_coded: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(self._rows(x_coded) @ self.fit.ls.coef, dtype=float)

    def predict(self, x_coded: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.transform.inverse(self.predict_fitted_scale(x_coded))

    def leverage_at(self, x_coded: NDArray[np.float64]) -> NDArray[np.float64]:
        """``d^2 = x0'(X'X)^-1 x0``: the prediction variance in units of sigma^2."""
        rows = self._rows(x_coded)
        return np.einsum("ij,jk,ik->i", rows, self.fit.ls.cov_unscaled, rows)

    def standard_error(self, x_coded: NDArray[np.float64]) -> NDArray[np.float64]:
        """Standard error of the mean prediction, fitted scale."""
        return np.sqrt(self.fit.ls.mse * self.leverage_at(x_coded))

    def interval_fitted_scale(
        self,
        x_coded: NDArray[np.float64],
        *,
        kind: IntervalKind = "prediction",
        confidence: float = 0.95,
        m: int = 1,
        proportion: float = DEFAULT_TOLERANCE_PROPORTION,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        if m < 1:
            raise ValueError("m (future runs averaged) must be at least 1")
        centre = self.predict_fitted_scale(x_coded)
        d2 = self.leverage_at(x_coded)
        s = float(np.sqrt(self.fit.ls.mse))
        df = self.fit.ls.df_resid
        if kind == "confidence":
            half = t_quantile(confidence, df) * s * np.sqrt(d2)
        elif kind == "prediction":
            half = t_quantile(confidence, df) * s * np.sqrt(1.0 / m + d2)
        elif kind == "tolerance":
            half = s * np.array([tolerance_factor(float(v), df, proportion, confidence)
                                 for v in d2])
        else:
            raise ValueError(f"unknown interval kind {kind!r}")
        return centre - half, centre + half

    def interval(
        self,
        x_coded: NDArray[np.float64],
        *,
        kind: IntervalKind = "prediction",
        confidence: float = 0.95,
        m: int = 1,
        proportion: float = DEFAULT_TOLERANCE_PROPORTION,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        lo, hi = self.interval_fitted_scale(x_coded, kind=kind, confidence=confidence, m=m,
                                            proportion=proportion)
        a, b = self.transform.inverse(lo), self.transform.inverse(hi)
        return (b, a) if self.transform.decreasing else (a, b)

