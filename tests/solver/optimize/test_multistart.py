"""Multi-start desirability search: optima checked against the fitted quadratic's calculus."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.optimize import minimize

from solver.errors import InputError, ModelError
from solver.optimize import optimize_study
from solver.optimize.constraints import no_constraints, to_coded_constraints
from solver.optimize.models import ResponseModels
from solver.optimize.search import local_search, merit
from solver.optimize.starts import Sampler, start_points

if TYPE_CHECKING:
    from conftest import FitFn, MakeStudy, OlsSurrogate


def true_hill(z: NDArray[np.float64]) -> NDArray[np.float64]:
    return 50 - 3 * (z[:, 0] - 0.3) ** 2 - 2 * (z[:, 1] + 0.4) ** 2 + 0.5 * z[:, 0] * z[:, 1]


@pytest.fixture
def hill(fit_ols: FitFn, grid3: NDArray[np.float64]) -> OlsSurrogate:
    rng = np.random.default_rng(0)
    return fit_ols("y", grid3, true_hill(grid3) + rng.normal(0, 0.05, len(grid3)))


def quadratic_parts(model: OlsSurrogate) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """b and B of y = b0 + b'z + z'Bz from the fitted coefficients (A, B, AB, A^2, B^2)."""
    assert model.terms == [(0, 0), (1, 0), (0, 1), (1, 1), (2, 0), (0, 2)]
    _b0, ba, bb, bab, baa, bbb = model.beta
    return np.array([ba, bb]), np.array([[baa, bab / 2], [bab / 2, bbb]])


def test_finds_the_stationary_point_of_the_fitted_quadratic(
    make_study: MakeStudy, hill: OlsSurrogate
) -> None:
    study = make_study([{"name": "y", "goal": "maximize", "lower": 40, "upper": 60}])
    b, big_b = quadratic_parts(hill)
    z_star = np.linalg.solve(2 * big_b, -b)
    res = optimize_study(study, [hill], {})
    opt = res.optimum
    z = np.array([opt.factors_coded["x1"], opt.factors_coded["x2"]])
    np.testing.assert_allclose(z, z_star, atol=1e-5)
    # actual units by hand: x1 = 5 + 5 z1 (0..10), x2 = 150 + 50 z2 (100..200)
    assert opt.factors["x1"] == pytest.approx(5 + 5 * z[0])
    assert opt.factors["x2"] == pytest.approx(150 + 50 * z[1])
    y_hat = float(hill.predict(z[None, :])[0])
    p = opt.predictions["y"]
    assert p.value == pytest.approx(y_hat)
    assert p.desirability == pytest.approx((y_hat - 40) / 20)
    assert opt.desirability == pytest.approx((y_hat - 40) / 20)
    assert p.pi_low < p.ci_low < p.value < p.ci_high < p.pi_high
    lo, hi = hill.interval(z[None, :], kind="prediction")
    assert (p.pi_low, p.pi_high) == pytest.approx((lo[0], hi[0]))


def test_solutions_are_sorted_distinct_and_at_most_top(
    make_study: MakeStudy, fit_ols: FitFn, grid3: NDArray[np.float64]
) -> None:
    # y = z1^2 + 0.1 z2 has two equal maxima, at (-1, 1) and (1, 1)
    rng = np.random.default_rng(1)
    y = grid3[:, 0] ** 2 + 0.1 * grid3[:, 1] + rng.normal(0, 1e-3, len(grid3))
    model = fit_ols("y", grid3, y)
    study = make_study(
        [{"name": "y", "goal": "maximize", "lower": 0, "upper": 2}], {"top": 4, "starts": 30}
    )
    sols = optimize_study(study, [model], {}).solutions
    assert 2 <= len(sols) <= 4
    ds = [s.desirability for s in sols]
    assert ds == sorted(ds, reverse=True)
    corners = sorted(round(s.factors_coded["x1"]) for s in sols[:2])
    assert corners == [-1, 1]
    assert all(s.factors_coded["x2"] == pytest.approx(1.0, abs=1e-6) for s in sols[:2])
    pts = np.array([list(s.factors_coded.values()) for s in sols])
    for i in range(len(pts)):
        for j in range(i):
            assert np.max(np.abs(pts[i] - pts[j])) > 0.01


def test_upper_constraint_in_actual_units_is_respected_and_active(
    make_study: MakeStudy, hill: OlsSurrogate
) -> None:
    # x1 + 0.1 x2 <= 17.5  <=>  5 (z1 + z2) <= -2.5: cuts off the unconstrained optimum
    cons = [{"coefficients": {"x1": 1.0, "x2": 0.1}, "upper": 17.5}]
    study = make_study(
        [{"name": "y", "goal": "maximize", "lower": 40, "upper": 60}], {"constraints": cons}
    )
    b, big_b = quadratic_parts(hill)
    a = np.array([1.0, 1.0])
    # KKT of max b'z + z'Bz subject to a'z = -0.5 (the constraint is active)
    kkt = np.block([[2 * big_b, -a[:, None]], [a[None, :], np.zeros((1, 1))]])
    z_con = np.linalg.solve(kkt, np.concatenate([-b, [-0.5]]))[:2]
    opt = optimize_study(study, [hill], {}).optimum
    assert opt.factors["x1"] + 0.1 * opt.factors["x2"] <= 17.5 + 1e-6
    z = np.array([opt.factors_coded["x1"], opt.factors_coded["x2"]])
    np.testing.assert_allclose(z, z_con, atol=1e-4)


def test_lower_constraint_and_every_reported_solution_feasible(
    make_study: MakeStudy, hill: OlsSurrogate
) -> None:
    cons = [
        {"coefficients": {"x1": 1.0}, "lower": 8.0},
        {"coefficients": {"x2": 1.0}, "lower": 110.0, "upper": 140.0},
    ]
    study = make_study(
        [{"name": "y", "goal": "maximize", "lower": 40, "upper": 60}],
        {"constraints": cons, "top": 10},
    )
    res = optimize_study(study, [hill], {})
    for s in res.solutions:
        assert s.factors["x1"] >= 8.0 - 1e-6
        assert 110.0 - 1e-6 <= s.factors["x2"] <= 140.0 + 1e-6
    assert res.optimum.factors["x1"] == pytest.approx(8.0, abs=1e-5)  # z1 = 0.6 > 0.3-ish


def test_constraint_excluding_the_box_is_named(make_study: MakeStudy, hill: OlsSurrogate) -> None:
    r = [{"name": "y", "goal": "maximize", "lower": 40, "upper": 60}]
    alone = make_study(
        r,
        {
            "constraints": [
                {"coefficients": {"x1": 1.0}, "upper": 5.0},
                {"coefficients": {"x1": 1.0, "x2": 1.0}, "lower": 1000.0},
            ]
        },
    )
    with pytest.raises(InputError) as err:
        optimize_study(alone, [hill], {})
    assert err.value.field == "optimizer.constraints.1"
    together = make_study(
        r,
        {
            "constraints": [
                {"coefficients": {"x1": 1.0}, "lower": 8.0},
                {"coefficients": {"x1": 2.0}, "upper": 4.0},
            ]
        },
    )
    with pytest.raises(InputError) as err:
        optimize_study(together, [hill], {})
    assert err.value.field == "optimizer.constraints"
    assert err.value.hint


def test_an_equality_written_as_two_sides_is_feasible(
    make_study: MakeStudy, hill: OlsSurrogate
) -> None:
    cons = [{"coefficients": {"x1": 1.0}, "lower": 3.0, "upper": 3.0}]
    study = make_study(
        [{"name": "y", "goal": "maximize", "lower": 40, "upper": 60}], {"constraints": cons}
    )
    opt = optimize_study(study, [hill], {}).optimum
    assert opt.factors["x1"] == pytest.approx(3.0, abs=1e-6)


def test_a_start_on_the_d_zero_plateau_still_reaches_the_optimum(
    make_study: MakeStudy, hill: OlsSurrogate
) -> None:
    b, big_b = quadratic_parts(hill)
    z_star = np.asarray(np.linalg.solve(2 * big_b, -b), dtype=np.float64)
    y_max = float(hill.predict(z_star[None, :])[0])
    study = make_study(
        [{"name": "y", "goal": "maximize", "lower": y_max - 0.3, "upper": y_max + 1.0}]
    )
    models = ResponseModels.from_study(study, [hill], {})
    corner = np.array([-1.0, -1.0])
    assert models.overall_d(models.predict(corner))[0] == 0.0
    # the plateau is real: plain -D gives the optimiser no slope from the corner
    plain = minimize(
        lambda z: -models.overall_d(models.predict(z))[0],
        corner,
        method="L-BFGS-B",
        bounds=[(-1, 1)] * 2,
    )
    assert models.overall_d(models.predict(plain.x))[0] == 0.0
    z = local_search(models, corner, no_constraints(2))
    np.testing.assert_allclose(z, z_star, atol=1e-4)
    assert merit(models, z[None, :])[0] < 0.0


def test_unreachable_limits_give_d_zero_the_closest_point_and_a_warning(
    make_study: MakeStudy, hill: OlsSurrogate
) -> None:
    study = make_study([{"name": "y", "goal": "maximize", "lower": 80, "upper": 90}])
    b, big_b = quadratic_parts(hill)
    res = optimize_study(study, [hill], {})
    assert res.optimum.desirability == 0.0
    assert res.warnings
    z = np.array(list(res.optimum.factors_coded.values()))
    np.testing.assert_allclose(z, np.linalg.solve(2 * big_b, -b), atol=1e-4)


def test_two_responses_trade_off_by_importance(
    make_study: MakeStudy, fit_ols: FitFn, grid3: NDArray[np.float64]
) -> None:
    rng = np.random.default_rng(2)
    y1 = 10 + 4 * grid3[:, 0] + rng.normal(0, 0.01, len(grid3))  # best at z1 = 1
    y2 = 10 - 4 * grid3[:, 0] + grid3[:, 1] ** 2 + rng.normal(0, 0.01, len(grid3))
    m1, m2 = fit_ols("a", grid3, y1), fit_ols("b", grid3, y2)

    def z1_at_optimum(ia: int, ib: int) -> float:
        study = make_study(
            [
                {"name": "a", "goal": "maximize", "importance": ia},
                {"name": "b", "goal": "maximize", "importance": ib},
            ]
        )
        ranges = {"a": (6.0, 14.0), "b": (6.0, 15.0)}
        return optimize_study(study, [m1, m2], ranges).optimum.factors_coded["x1"]

    assert z1_at_optimum(5, 1) > z1_at_optimum(3, 3) > z1_at_optimum(1, 5)


def test_seed_reproduces_and_design_points_are_used(
    make_study: MakeStudy, hill: OlsSurrogate, grid3: NDArray[np.float64]
) -> None:
    study = make_study(
        [{"name": "y", "goal": "maximize", "lower": 40, "upper": 60}], {"starts": 5, "seed": 7}
    )
    a = optimize_study(study, [hill], {}, design_points=grid3).to_dict()
    b = optimize_study(study, [hill], {}, design_points=grid3).to_dict()
    assert a == b
    s1 = start_points(5, 2, seed=7, design_points=grid3)
    s2 = start_points(5, 2, seed=8, design_points=grid3)
    assert s1.shape == (5 + 9, 2)  # the four repeated centre runs count once
    assert not np.allclose(s1[:5], s2[:5])
    np.testing.assert_array_equal(s1[5:], s2[5:])
    with pytest.raises(InputError) as err:
        optimize_study(study, [hill], {}, design_points=np.ones((3, 3)))
    assert err.value.field == "design_points"


@pytest.mark.parametrize("sampler", ["lhs", "sobol"])
def test_space_filling_starts_fill_the_coded_box(sampler: Sampler) -> None:
    s = start_points(16, 3, seed=1, sampler=sampler)
    assert s.shape == (16, 3)
    assert np.all(np.abs(s) <= 1.0)
    # each coordinate spreads over the box: every half-interval of each axis is visited
    for j in range(3):
        assert np.sum(s[:, j] < 0) >= 4 and np.sum(s[:, j] > 0) >= 4
    np.testing.assert_array_equal(s, start_points(16, 3, seed=1, sampler=sampler))


def test_all_goals_none_and_mismatched_models_are_errors(
    make_study: MakeStudy, hill: OlsSurrogate
) -> None:
    with pytest.raises(InputError) as err:
        optimize_study(make_study([{"name": "y"}]), [hill], {})
    assert err.value.field == "responses"
    study = make_study([{"name": "z", "goal": "maximize", "lower": 0, "upper": 1}])
    with pytest.raises(ModelError) as merr:
        optimize_study(study, [hill], {})
    assert merr.value.field == "surrogates"


def test_constraints_convert_to_coded_units_by_hand(make_study: MakeStudy) -> None:
    study = make_study(
        [{"name": "y", "goal": "maximize", "lower": 0, "upper": 1}],
        {"constraints": [{"coefficients": {"x1": 2.0, "x2": -0.1}, "lower": -5.0, "upper": 4.0}]},
    )
    c = to_coded_constraints(study.optimizer.constraints, study.factors)
    # 2 (5 + 5 z1) - 0.1 (150 + 50 z2) = -5 + 10 z1 - 5 z2
    np.testing.assert_allclose(c.a, [[10.0, -5.0]])
    np.testing.assert_allclose([c.lower[0], c.upper[0]], [0.0, 9.0], atol=1e-12)


def test_latin_hypercube_puts_one_point_in_every_slice_of_every_axis() -> None:
    from solver.optimize.starts import latin_hypercube

    n, k = 37, 4
    u = latin_hypercube(n, k, np.random.default_rng(3))
    assert u.shape == (n, k) and np.all((u >= 0) & (u < 1))
    for j in range(k):
        assert sorted(np.floor(u[:, j] * n).astype(int).tolist()) == list(range(n))
