"""Box-Cox against scipy and statsmodels; canonical analysis against the surface itself."""

from __future__ import annotations

import math

import numpy as np
import pytest
import statsmodels.api as sm
from scipy import stats

from solver.data.results import ResultsTable
from solver.rsm.boxcox import box_cox, log_likelihood
from solver.rsm.canonical import canonical_analysis
from solver.rsm.fit import TermFit, fit_terms
from solver.rsm.model import FittedModel
from solver.rsm.terms import model_matrix, model_terms
from solver.study import Study

RNG = np.random.default_rng(2024)
X2 = np.array([[a, b] for a in (-1, 0, 1) for b in (-1, 0, 1)] * 2, dtype=float)


def test_mean_model_log_likelihood_is_scipys() -> None:
    y = RNG.lognormal(1.0, 0.4, 25)
    x = np.zeros((25, 1))
    terms = model_terms(1, "mean")
    for lam in (-1.3, -0.5, 0.0, 0.7, 2.0):
        assert log_likelihood(x, y, terms, lam) == pytest.approx(stats.boxcox_llf(lam, y),
                                                                 rel=1e-10)


def test_mean_model_best_lambda_and_lr_interval_are_scipys() -> None:
    y = RNG.gamma(4.0, 2.0, 40)
    x = np.zeros((40, 1))
    bc = box_cox(x, y, model_terms(1, "mean"), ci_method="chi2")
    _, lam, (lo, hi) = stats.boxcox(y, alpha=0.05)
    assert bc.best == pytest.approx(lam, abs=1e-5)
    assert bc.ci_low == pytest.approx(lo, abs=1e-5)
    assert bc.ci_high == pytest.approx(hi, abs=1e-5)


def test_regression_log_likelihood_is_statsmodels_plus_jacobian() -> None:
    y = np.exp(1 + 0.5 * X2[:, 0] - 0.3 * X2[:, 1] + RNG.normal(0, 0.1, len(X2)))
    terms = model_terms(2, "linear")
    exog = model_matrix(X2, terms)
    n = len(y)
    for lam in (-1.0, 0.0, 0.5, 1.0):
        z = np.log(y) if lam == 0 else (y**lam - 1) / lam
        llf = sm.OLS(z, exog).fit().llf
        expected = llf + (lam - 1) * np.log(y).sum() + n / 2 * (math.log(2 * math.pi) + 1)
        assert log_likelihood(X2, y, terms, lam) == pytest.approx(expected, rel=1e-10)


def test_t_interval_matches_an_independent_grid_search() -> None:
    y = np.exp(2 + 0.8 * X2[:, 0] + 0.4 * X2[:, 1] + RNG.normal(0, 0.15, len(X2)))
    terms = model_terms(2, "linear")
    bc = box_cox(X2, y, terms)
    exog = model_matrix(X2, terms)
    g = math.exp(np.log(y).mean())
    grid = np.linspace(-3, 3, 6001)
    z = np.column_stack([g * np.log(y) if abs(lam) < 1e-12 else
                         (y**lam - 1) / (lam * g ** (lam - 1)) for lam in grid])
    _, sse, *_ = np.linalg.lstsq(exog, z, rcond=None)  # residual SS of every column at once
    df = len(y) - exog.shape[1]
    limit = sse.min() * (1 + stats.t.ppf(0.975, df) ** 2 / df)
    inside = grid[sse <= limit]
    assert bc.best == pytest.approx(grid[np.argmin(sse)], abs=1.5e-3)
    assert bc.ci_low == pytest.approx(inside.min(), abs=1.5e-3)
    assert bc.ci_high == pytest.approx(inside.max(), abs=1.5e-3)
    assert not bc.contains(1.0)
    assert bc.recommended.kind == "log"  # the truth is multiplicative


def test_no_transform_when_one_is_inside(study: Study, table: ResultsTable) -> None:
    y = table.responses["chopping_rate"]
    bc = box_cox(table.coded, y, model_terms(3, "quadratic"))
    assert bc.contains(1.0)
    assert bc.recommended.kind == "none" and bc.shift == 0.0


def test_non_positive_values_are_shifted_and_said_so() -> None:
    y = 1 + 0.5 * X2[:, 0] + RNG.normal(0, 0.2, len(X2))
    y -= y.min()  # one value exactly 0
    bc = box_cox(X2, y, model_terms(2, "linear"))
    assert bc.shift > 0 and "added" in bc.note
    assert np.all(y + bc.shift > 0)


def _quadratic_model(
    b0: float, b: np.ndarray, big: np.ndarray
) -> tuple[TermFit, FittedModel]:
    """A fitted model whose surface is exactly b0 + x'b + x'Bx (fitted to noiseless data)."""
    x = np.array([[a, c] for a in (-1, 0, 1) for c in (-1, 0, 1)], dtype=float)
    y = b0 + x @ b + np.einsum("ij,jk,ik->i", x, big, x)
    fit = fit_terms(x, y, model_terms(2, "quadratic"))
    return fit, FittedModel("y", "", ("A", "B"), fit)


@pytest.mark.parametrize(
    ("big", "nature", "ridge"),
    [
        (np.array([[-2.0, 0.5], [0.5, -1.0]]), "maximum", False),
        (np.array([[2.0, 0.5], [0.5, 1.0]]), "minimum", False),
        (np.array([[2.0, 0.3], [0.3, -1.0]]), "saddle", False),
        # a ridge keeps its nature (the issue: "ridge" hid whether it is a maximum)
        (np.array([[-2.0, 0.0], [0.0, -0.01]]), "maximum", True),
        (np.array([[2.0, 0.0], [0.0, 0.01]]), "minimum", True),
        (np.array([[-2.0, 0.0], [0.0, 0.01]]), "saddle", True),
    ],
)
def test_canonical_nature_and_stationary_point(big: np.ndarray, nature: str, ridge: bool) -> None:
    b = np.array([0.4, -0.3])
    fit, model = _quadratic_model(5.0, b, big)
    c = canonical_analysis(fit.terms, fit.term_coef, 2)
    assert c is not None and c.nature == nature and c.ridge is ridge
    np.testing.assert_allclose(sorted(c.eigenvalues), sorted(np.linalg.eigvalsh(big)), atol=1e-9)
    xs = c.stationary_coded
    assert xs is not None
    # the gradient of the fitted surface vanishes there (central differences)
    h = 1e-5
    grad = [(model.predict(xs + h * e) - model.predict(xs - h * e))[0] / (2 * h)
            for e in np.eye(2)]
    np.testing.assert_allclose(grad, [0.0, 0.0], atol=1e-6)
    assert c.predicted == pytest.approx(model.predict(xs)[0], rel=1e-12)
    assert c.inside_region == bool(np.all(np.abs(xs) <= 1))


def test_canonical_only_for_second_order_models() -> None:
    fit, _ = _quadratic_model(1.0, np.array([1.0, 1.0]), np.diag([-1.0, -1.0]))
    lin = fit_terms(fit.x_coded, fit.y, model_terms(2, "linear"))
    assert canonical_analysis(lin.terms, lin.term_coef, 2) is None
    # a 2FI model has degree 2 but no curvature term: no canonical analysis (the contract)
    two_fi = fit_terms(fit.x_coded, fit.y, model_terms(2, "2fi"))
    assert two_fi.terms[-1] == (1, 1)
    assert canonical_analysis(two_fi.terms, two_fi.term_coef, 2) is None
