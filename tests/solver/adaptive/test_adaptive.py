"""The surrogate-guided loop: its bad input, the GP, the acquisition functions against
closed forms and pymoo, and the loop itself on a known response surface."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from pymoo.indicators.hv import HV
from scipy import stats

from solver.adaptive import Observation, decide
from solver.adaptive.acquisition import expected_improvement_d, hypervolume, pareto_front
from solver.adaptive.gp import GaussianProcess
from solver.adaptive.report import final_report
from solver.data.results import ResultsTable
from solver.design import build_design
from solver.design.coding import to_actual
from solver.errors import InputError
from solver.optimize.models import ResponseModels
from solver.study import Study, study_from_mapping


def _doc(**design: Any) -> dict[str, Any]:
    return {
        "name": "t",
        "factors": [{"name": "a", "low": 0, "high": 10}, {"name": "b", "low": 5, "high": 7}],
        "design": {"type": "adaptive", "budget": 20, **design},
        "responses": [{"name": "y", "goal": "maximize", "lower": 0, "upper": 10}],
    }


@pytest.mark.parametrize("change, match", [
    ({"budget": 4}, "smaller than the initial design"),
    ({"initial": {"runs": 30}}, "smaller than the initial design"),
    ({"tolerance": {"location": 1e-5}}, "cannot be met"),
    ({"tolerance": {"desirability": 1e-6}}, "cannot be met"),
    ({"budget": 7, "tolerance": {"patience": 3}}, "stopping rule cannot be met"),
])
def test_bad_adaptive_designs_are_refused(change: dict[str, Any], match: str) -> None:
    doc = _doc()
    doc["design"].update(change)
    with pytest.raises(InputError, match=match):
        study_from_mapping(doc)


def test_adaptive_needs_goals_and_a_budget_and_its_keys_need_adaptive() -> None:
    doc = _doc()
    doc["responses"].append({"name": "z"})
    with pytest.raises(InputError, match="no goal") as err:
        study_from_mapping(doc)
    assert err.value.field == "responses.1.goal"  # the whole-document check names its field
    doc = _doc()
    del doc["design"]["budget"]
    with pytest.raises(InputError, match="needs a budget"):
        study_from_mapping(doc)
    doc = _doc()
    doc["design"] = {"type": "full_factorial", "budget": 10}
    with pytest.raises(InputError, match="only an adaptive design"):
        study_from_mapping(doc)


def test_initial_design_is_a_seeded_latin_hypercube() -> None:
    study = study_from_mapping(_doc(seed=4))
    d = build_design(study)
    assert d.n_runs == 6  # 2k + 2
    for j in range(2):  # one point in each of the n strata of every factor
        strata = np.floor((d.coded[:, j] + 1) / 2 * d.n_runs).astype(int)
        assert sorted(strata.tolist()) == list(range(d.n_runs))
    np.testing.assert_array_equal(build_design(study).coded, d.coded)
    other = build_design(study_from_mapping(_doc(seed=5)))
    assert not np.allclose(np.sort(other.coded, axis=0), np.sort(d.coded, axis=0))


def test_gp_interpolates_a_smooth_function_and_is_unsure_away_from_runs() -> None:
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, (25, 2))
    f = np.sin(2 * x[:, 0]) + x[:, 1] ** 2
    gp = GaussianProcess.fit("y", x, f, seed=0)
    probe = rng.uniform(-0.8, 0.8, (50, 2))
    truth = np.sin(2 * probe[:, 0]) + probe[:, 1] ** 2
    assert np.max(np.abs(gp.predict(probe) - truth)) < 0.1
    _, sd_near = gp.mean_sd(x[:1])
    _, sd_far = gp.mean_sd(np.array([[3.0, 3.0]]))
    assert sd_far[0] > 5 * sd_near[0]


class _Fixed:
    """A 'GP' with a given posterior mean and sd everywhere (for closed forms)."""

    name = "y"

    def __init__(self, mean: float, sd: float):
        self.m, self.s = mean, sd

    def mean_sd(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = len(np.atleast_2d(x))
        return np.full(n, self.m), np.full(n, self.s)

    def predict(self, x: np.ndarray) -> np.ndarray:
        return self.mean_sd(x)[0]

    def interval(self, x: np.ndarray, **_: Any) -> tuple[np.ndarray, np.ndarray]:
        m = self.predict(x)
        return m, m


def test_expected_improvement_of_d_matches_the_closed_form() -> None:
    """One maximised response with a linear ramp far from its clips: D = (y - lo) / span,
    so EI = s (u Phi(u) + phi(u)) with u = (mu - best) / s, all in d units."""
    study = study_from_mapping(_doc())
    gp = _Fixed(5.0, 0.8)
    models = ResponseModels.from_study(study, [gp], {})  # type: ignore[list-item]
    z = np.random.default_rng(1).standard_normal((200_000, 1))
    best = 0.55
    ei = expected_improvement_d(models, [gp], np.zeros((1, 2)), best, z)  # type: ignore[list-item]
    mu, s = 0.5, 0.08
    u = (mu - best) / s
    exact = s * (u * stats.norm.cdf(u) + stats.norm.pdf(u))
    assert ei[0] == pytest.approx(exact, rel=0.02)


def test_hypervolume_matches_pymoo() -> None:
    rng = np.random.default_rng(2)
    for m in (2, 3):
        pts = rng.uniform(0.05, 1, (12, m))
        front = pareto_front(pts)
        assert all(not np.any(np.all(front >= p, axis=1) & np.any(front > p, axis=1))
                   for p in front)
        assert hypervolume(front) == pytest.approx(float(HV(ref_point=np.zeros(m))(-pts)))


def _quadratic_study(**design: Any) -> Study:
    doc = _doc(**design)
    return study_from_mapping(doc)


def _truth(study: Study, x: np.ndarray) -> np.ndarray:
    # maximum 9 at coded (0.4, -0.3)
    return 9.0 - 4 * (x[:, 0] - 0.4) ** 2 - 3 * (x[:, 1] + 0.3) ** 2 - x[:, 0] * x[:, 1] * 0


def _run(study: Study, free: int = 1) -> tuple[list[Observation], Any]:
    x0 = build_design(study).coded
    obs = [Observation(tuple(x), {"y": float(y)}, 0)
           for x, y in zip(x0, _truth(study, x0), strict=True)]
    b = 0
    cache: dict[Any, Any] = {}
    while True:
        dec = decide(study, obs, spent=len(obs), free=free, cache=cache)
        if dec.action == "stop":
            return obs, dec
        b += 1
        obs += [Observation(tuple(x), {"y": float(y)}, b)
                for x, y in zip(dec.points, _truth(study, dec.points), strict=True)]


def test_loop_finds_the_optimum_and_stops_when_stable() -> None:
    study = _quadratic_study(budget=20, tolerance={"location": 0.05, "desirability": 0.005})
    obs, dec = _run(study)
    assert dec.reason == "stable" and len(obs) < 20
    assert "stable" in dec.message
    np.testing.assert_allclose(dec.optimum.coded, [0.4, -0.3], atol=0.05)
    assert dec.optimum.desirability == pytest.approx(0.9, abs=0.005)
    table = ResultsTable([str(i + 1) for i in range(len(obs))],
                         to_actual(np.array([o.coded for o in obs]), study.factors),
                         np.array([o.coded for o in obs]),
                         {"y": np.array([o.values["y"] for o in obs])})
    doc = final_report(study, table, dec)
    assert doc["responses"]["y"]["model"]["order"] == "quadratic"
    assert any(r["source"] == "A^2" for r in doc["responses"]["y"]["anova"])
    assert doc["adaptive"]["stopped"] == "stable"


def test_loop_says_when_the_budget_ran_out_and_is_a_pure_function() -> None:
    study = _quadratic_study(budget=8, tolerance={"patience": 2})
    obs, dec = _run(study)
    assert dec.reason == "budget" and len(obs) == 8 and "budget" in dec.message
    again = decide(study, obs[:7], spent=7, free=1)
    once_more = decide(study, obs[:7], spent=7, free=1)
    np.testing.assert_array_equal(again.points, once_more.points)
    batch = decide(study, obs[:6], spent=6, free=2)
    assert batch.points.shape == (2, 2)
    assert np.max(np.abs(batch.points[0] - batch.points[1])) > 1e-6


def test_ehvi_for_two_conflicting_responses() -> None:
    doc = _doc(acquisition="ehvi", budget=12)
    doc["responses"].append({"name": "z", "goal": "maximize", "lower": 0, "upper": 10})
    study = study_from_mapping(doc)
    x0 = build_design(study).coded
    obs = [Observation(tuple(x), {"y": 5 + 4 * x[0], "z": 5 - 4 * x[0] + x[1]}, 0) for x in x0]
    dec = decide(study, obs, spent=len(obs), free=2)
    assert dec.acquisition == "ehvi" and dec.points.shape == (2, 2)
    assert np.all(np.abs(dec.points) <= 1.0)
    single = _doc(acquisition="ehvi")
    with pytest.raises(InputError, match="two or more responses"):
        decide(study_from_mapping(single), obs, spent=6, free=1)


def test_trend_is_the_polynomial_that_predicts_left_out_runs_best() -> None:
    from solver.adaptive.gp import press, trend_terms
    from solver.rsm.terms import model_matrix, model_terms

    rng = np.random.default_rng(4)
    x = rng.uniform(-1, 1, (16, 2))
    f = model_matrix(x, model_terms(2, "quadratic"))
    y = 3 - x[:, 0] ** 2 - 2 * x[:, 1] ** 2 + 0.5 * x[:, 0] + rng.normal(0, 0.01, 16)
    brute = sum(
        (y[i] - f[i] @ np.linalg.lstsq(np.delete(f, i, 0), np.delete(y, i), rcond=None)[0]) ** 2
        for i in range(16)
    )
    assert press(f, y) == pytest.approx(brute, rel=1e-9)
    assert trend_terms(x, y) == model_terms(2, "quadratic")
    wavy = np.sin(9 * x[:, 0]) * np.cos(7 * x[:, 1])
    assert len(trend_terms(x, wavy)) < len(model_terms(2, "quadratic"))
    assert trend_terms(x[:4], y[:4]) == model_terms(2, "mean")  # too few runs for a slope


def test_surrogate_choice_quadratic_for_a_noisy_bowl_gp_for_a_wavy_surface() -> None:
    from solver.adaptive.choice import fit_response
    from solver.adaptive.quadratic import QuadraticPosterior
    from solver.rsm.fit import fit_terms
    from solver.rsm.terms import model_terms

    rng = np.random.default_rng(7)
    x = rng.uniform(-1, 1, (14, 2))
    bowl = 3 - x[:, 0] ** 2 - 2 * x[:, 1] ** 2 + 0.5 * x[:, 0] + rng.normal(0, 0.3, 14)
    chosen = fit_response("y", x, bowl, seed=0)
    assert chosen.kind == "quadratic"
    # the posterior of the mean is the linear model's: s^2 f'(X'X)^-1 f, mean f'b
    terms = tuple(model_terms(2, "quadratic"))
    ref = fit_terms(x, bowl, terms)
    probe = np.array([[0.2, -0.5], [1.0, 1.0]])
    mean, sd = chosen.mean_sd(probe)
    rows = ref.rows(probe)
    np.testing.assert_allclose(mean, rows @ ref.ls.coef)
    np.testing.assert_allclose(sd**2, ref.ls.mse * np.sum(rows @ ref.ls.cov_unscaled * rows, 1))
    assert sd[1] > sd[0]  # the corner is further from the runs' centre of mass
    believed = chosen.conditioned(np.vstack([x, probe[:1]]), np.append(bowl, mean[0]))
    assert isinstance(believed, QuadraticPosterior)
    assert believed.mean_sd(probe[:1])[1][0] < sd[0]  # a believed run narrows it there
    assert believed.predict(probe[:1])[0] == pytest.approx(mean[0])
    wavy = np.sin(6 * x[:, 0]) * np.cos(5 * x[:, 1])
    assert fit_response("y", x, wavy, seed=0).kind == "gp"
    assert fit_response("y", x[:7], bowl[:7], seed=0).kind == "gp"  # too few runs for it


@pytest.mark.parametrize("change, match", [
    ({"budget": 5}, "smaller than the initial design"),
    ({"tolerance": {"location": 1e-5}}, "cannot be met"),
    ({"budget": 7, "tolerance": {"patience": 2}}, "stopping rule cannot be met"),
    ({"response_goal": "none"}, "no goal"),
])
def test_cli_refuses_a_bad_adaptive_study_with_exit_2_and_one_line(
    change: dict[str, Any], match: str, tmp_path: Any, capsys: pytest.CaptureFixture[str],
) -> None:
    import yaml

    from solver.cli.main import main

    doc = _doc()
    goal = change.pop("response_goal", None)
    doc["design"].update(change)
    if goal is not None:
        doc["responses"].append({"name": "z", "goal": goal})
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    code = main(["design", str(path)])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and match in err


def test_alternate_placement_takes_every_other_run_d_optimal_for_the_quadratic() -> None:
    """``bench.adaptive --placement alternate``: the first pick after the initial design
    maximises det(X'X) of the quadratic over the 3^k grid (the project's coordinate
    exchange), the next one is the acquisition's, as with the default placement."""
    import itertools

    from solver.rsm.terms import model_matrix, model_terms

    study = _quadratic_study(budget=20, seed=3)
    x0 = build_design(study).coded
    obs = [Observation(tuple(x), {"y": float(y)}, 0)
           for x, y in zip(x0, _truth(study, x0), strict=True)]
    terms = model_terms(2, "quadratic")

    def logdet(extra: np.ndarray) -> float:
        f = model_matrix(np.vstack([x0, extra]), terms)
        return float(np.linalg.slogdet(f.T @ f)[1])

    grid = np.array(list(itertools.product((-1.0, 0.0, 1.0), repeat=2)))
    dec = decide(study, obs, spent=len(obs), free=2, placement="alternate")
    ei = decide(study, obs, spent=len(obs), free=1)
    assert dec.points.shape == (2, 2)
    assert any(np.allclose(dec.points[0], g) for g in grid)
    assert logdet(dec.points[0]) == pytest.approx(max(logdet(g) for g in grid))
    assert logdet(dec.points[0]) > logdet(ei.points[0])
    run = Observation(tuple(dec.points[0]), {"y": float(_truth(study, dec.points[:1])[0])}, 1)
    more = [*obs, run]
    np.testing.assert_array_equal(
        decide(study, more, spent=len(more), free=1, placement="alternate").points,
        decide(study, more, spent=len(more), free=1).points)


def _lhs(n: int, k: int, seed: int) -> np.ndarray:
    from scipy.stats import qmc

    return 2.0 * qmc.LatinHypercube(d=k, seed=seed).random(n) - 1.0


def _bumps(x: np.ndarray) -> np.ndarray:
    """A smooth, noise-free, multimodal response in three factors (Hartmann-like)."""
    centres = np.array([[-0.5, 0.2, 0.6], [0.6, -0.4, -0.3], [0.1, 0.7, -0.7]])
    depth = np.array([1.0, 1.3, 0.8])
    sq = np.sum((x[:, None, :] - centres[None, :, :]) ** 2, axis=2)
    return np.asarray(-np.sum(depth * np.exp(-sq / 0.6), axis=1))


def test_leave_one_out_densities_of_the_quadratic_and_the_gp_are_the_brute_force_ones() -> None:
    """``press_logpdf``: the fit without run i predicts it as Student's t (n - p - 1 df,
    scale s_(i) sqrt(1 + f_i'(X_(i)'X_(i))^-1 f_i)). ``loo_logpdf``: universal kriging is
    the limit of simple kriging with a vague prior on the trend's coefficients (the trend's
    covariance tau^2 F F' added, tau large), conditioned by the textbook Gaussian formulas."""
    from solver.adaptive.gp import press_logpdf
    from solver.rsm.terms import model_matrix, model_terms

    rng = np.random.default_rng(7)
    x = rng.uniform(-1, 1, (14, 2))
    y = 3 - x[:, 0] ** 2 - 2 * x[:, 1] ** 2 + 0.5 * x[:, 0] + rng.normal(0, 0.3, 14)
    f = model_matrix(x, model_terms(2, "quadratic"))
    brute = []
    for i in range(14):
        keep = np.arange(14) != i
        b = np.linalg.lstsq(f[keep], y[keep], rcond=None)[0]
        e = y[keep] - f[keep] @ b
        df = 13 - f.shape[1]
        var = (e @ e / df) * (1 + f[i] @ np.linalg.inv(f[keep].T @ f[keep]) @ f[i])
        brute.append(stats.t.logpdf(y[i], df, loc=f[i] @ b, scale=np.sqrt(var)))
    np.testing.assert_allclose(press_logpdf(f, y), brute, rtol=1e-9)

    gp = GaussianProcess.fit("y", x, np.sin(3 * x[:, 0]) + x[:, 1] ** 2, seed=0)
    yy = np.sin(3 * x[:, 0]) + x[:, 1] ** 2
    scale2 = float(np.asarray(gp.regressor._y_train_std).ravel()[0]) ** 2
    ft = model_matrix(x, gp.terms)
    cov = scale2 * gp.regressor.kernel_(x) + 1e6 * ft @ ft.T
    limit = []
    for i in range(14):
        keep = np.arange(14) != i
        w = np.linalg.solve(cov[np.ix_(keep, keep)], cov[keep, i])
        mean = w @ yy[keep]
        var = cov[i, i] - cov[keep, i] @ w
        limit.append(stats.norm.logpdf(yy[i], mean, np.sqrt(var)))
    np.testing.assert_allclose(gp.loo_logpdf(x, yy), limit, rtol=1e-4, atol=1e-4)


@pytest.mark.parametrize("rule", ["lof", "lof25"])
def test_lack_of_fit_test_passes_noisy_bowls_and_catches_a_multimodal_response(rule: str) -> None:
    """``rule="lof"``: residuals of a quadratic truth seen through noise are independent,
    so the REML likelihood ratio stays below chi-squared(k + 1)'s 95 % point in most of
    twelve noise draws (expected about 0.6 of 12 above it); a smooth noise-free response
    with three basins, on enough runs (the test has little power on 17 scattered runs: the
    record in docs/adaptive.md), leaves correlated residuals and is given the GP."""
    from threadpoolctl import threadpool_limits

    from solver.adaptive.choice import fit_response
    from solver.adaptive.lack_of_fit import likelihood_ratio
    from solver.rsm.terms import model_matrix, model_terms

    def bowl(x: np.ndarray) -> np.ndarray:
        return 90 - 3 * x[:, 0] ** 2 - 2 * (x[:, 1] - 0.3) ** 2 + x[:, 0] * x[:, 2] + 2 * x[:, 2]

    critical = stats.chi2.ppf(0.95 if rule == "lof" else 0.75, 4)
    rng = np.random.default_rng(0)
    with threadpool_limits(limits=1, user_api="blas"):
        x = _lhs(17, 3, seed=1)
        f = model_matrix(x, model_terms(3, "quadratic"))
        ratios = [likelihood_ratio(x, f, bowl(x) + rng.normal(0, 0.7, 17)) for _ in range(12)]
        assert sum(r >= critical for r in ratios) <= (2 if rule == "lof" else 6)
        noisy = bowl(x) + rng.normal(0, 0.7, 17)
        assert fit_response("y", x, noisy, rule=rule).kind == "quadratic"  # type: ignore[arg-type]
        x = _lhs(30, 3, seed=2)
        assert likelihood_ratio(x, model_matrix(x, model_terms(3, "quadratic")),
                                _bumps(x)) > 1.5 * critical
        assert fit_response("y", x, _bumps(x), rule=rule).kind == "gp"  # type: ignore[arg-type]
        assert fit_response("y", x, bowl(x) + rng.normal(0, 0.7, 30),
                            rule=rule).kind == "quadratic"  # type: ignore[arg-type]


def test_stacking_weight_and_the_averaged_posterior() -> None:
    """The weight maximises sum log(w p_q + (1 - w) p_gp): where the optimum is inside
    (0, 1) the derivative sum (p_q - p_gp) / (w p_q + (1 - w) p_gp) is zero; one model
    better at every run takes all the weight. The averaged posterior's mean is the weighted
    mean, its variance the mixture's."""
    from solver.adaptive.averaged import AveragedPosterior
    from solver.adaptive.choice import stacking_weight
    from solver.adaptive.quadratic import QuadraticPosterior
    from solver.rsm.terms import model_terms

    rng = np.random.default_rng(3)
    lq, lg = rng.normal(-1, 0.6, 15), rng.normal(-1, 0.6, 15)
    w = stacking_weight(lq, lg)
    pq, pg = np.exp(lq), np.exp(lg)
    assert 0 < w < 1
    assert np.sum((pq - pg) / (w * pq + (1 - w) * pg)) == pytest.approx(0.0, abs=1e-4)
    assert stacking_weight(lg + 1.0, lg) == 1.0 and stacking_weight(lq, lq + 1.0) == 0.0
    x = rng.uniform(-1, 1, (14, 2))
    y = 3 - x[:, 0] ** 2 + np.sin(4 * x[:, 1]) + rng.normal(0, 0.1, 14)
    quad = QuadraticPosterior.fit_to("y", x, y, tuple(model_terms(2, "quadratic")))
    gp = GaussianProcess.fit("y", x, y)
    avg = AveragedPosterior("y", quad, gp, 0.3)
    probe = rng.uniform(-1, 1, (5, 2))
    (mq, sq), (mg, sg) = quad.mean_sd(probe), gp.mean_sd(probe)
    mean, sd = avg.mean_sd(probe)
    np.testing.assert_allclose(mean, 0.3 * mq + 0.7 * mg)
    draws = np.where(rng.uniform(size=(200_000, 1)) < 0.3,
                     mq + sq * rng.standard_normal((200_000, 5)),
                     mg + sg * rng.standard_normal((200_000, 5)))
    np.testing.assert_allclose(sd, draws.std(axis=0), rtol=0.02)
    believed = avg.conditioned(np.vstack([x, probe[:1]]), np.append(y, mean[0]))
    assert isinstance(believed, AveragedPosterior) and believed.weight == 0.3


def test_the_optimum_can_be_found_on_surrogates_of_another_rule() -> None:
    """``decide(..., optimum_rule=...)``: the optimum (and the models it reports) come from
    the rule given (by default ``lof25``), the next runs from the GP that ``one_se``
    keeps. With the runs of a noisy bowl in two factors (12 runs: the lack-of-fit test
    has its k + 2 = 4 residual degrees of freedom; a noise draw where ``one_se`` keeps the
    GP) the optimum is the quadratic's; 20 runs of a wavy surface keep the GP (a surface
    wavier than the runs' spacing resolves looks like noise to the test: sin(5 a) cos(4 b)
    passes it on these runs)."""
    from solver.adaptive.choice import fit_response

    study = _quadratic_study(budget=30, seed=2)
    x = _lhs(12, 2, seed=1)
    rng = np.random.default_rng(3)
    noisy = _truth(study, x) + rng.normal(0, 0.6, 12)
    obs = [Observation(tuple(p), {"y": float(v)}, 0) for p, v in zip(x, noisy, strict=True)]
    assert fit_response("y", x, noisy, seed=2).kind == "gp"  # what one_se keeps here
    plain = decide(study, obs, spent=12, free=1, optimum_rule="one_se")
    split = decide(study, obs, spent=12, free=1)  # the default: lof25
    assert plain.optimum.models == {"y": "gp"}
    assert split.optimum.models == {"y": "quadratic"}
    assert abs(split.optimum.desirability - plain.optimum.desirability) > 1e-6
    x = _lhs(20, 2, seed=1)
    wavy = 5 + 4 * np.sin(2 * x[:, 0]) * np.cos(2 * x[:, 1])
    obs = [Observation(tuple(p), {"y": float(v)}, 0) for p, v in zip(x, wavy, strict=True)]
    assert decide(study, obs, spent=20, free=1).optimum.models == {"y": "gp"}


def test_quadratic_placements_augment_the_quadratic_once_it_places_the_runs() -> None:
    """``bench.adaptive --placement quad_d | quad_i``: while every placing surrogate is the
    quadratic (``rule="lof25"`` on 12 noisy runs of a bowl in two factors, as in the test
    above), each pick is the quadratic's own augmentation: ``quad_d`` the grid point that
    maximises det(X'X), ``quad_i`` a run that lowers the quadratic's average prediction
    variance over the box of half-width 0.5 around the predicted optimum more than the
    acquisition's pick does and nearly as much as the best point of a fine grid (computed
    here by inverting X'X afresh). Where the GP places the runs (``one_se`` here) both are
    the acquisition's picks."""
    import itertools

    from solver.rsm.terms import model_matrix, model_terms

    study = _quadratic_study(budget=30, seed=2)
    x = _lhs(12, 2, seed=1)
    rng = np.random.default_rng(3)
    noisy = _truth(study, x) + rng.normal(0, 0.6, 12)
    obs = [Observation(tuple(p), {"y": float(v)}, 0) for p, v in zip(x, noisy, strict=True)]
    terms = model_terms(2, "quadratic")

    def logdet(extra: np.ndarray) -> float:
        f = model_matrix(np.vstack([x, extra]), terms)
        return float(np.linalg.slogdet(f.T @ f)[1])

    lof = {"rule": "lof25", "optimum_rule": "lof25"}
    ei = decide(study, obs, spent=12, free=1, **lof)
    assert ei.optimum.models == {"y": "quadratic"}
    grid3 = np.array(list(itertools.product((-1.0, 0.0, 1.0), repeat=2)))
    d = decide(study, obs, spent=12, free=2, placement="quad_d", **lof)
    assert d.points.shape == (2, 2)
    assert any(np.allclose(d.points[0], g) for g in grid3)
    assert logdet(d.points[0]) == pytest.approx(max(logdet(g) for g in grid3))
    assert logdet(np.vstack([d.points[0], d.points[1]])) == pytest.approx(
        max(logdet(np.vstack([d.points[0], g])) for g in grid3))

    centre = ei.optimum.coded
    lo, hi = np.maximum(centre - 0.5, -1.0), np.minimum(centre + 0.5, 1.0)
    axes = [np.linspace(a, b, 21) for a, b in zip(lo, hi, strict=True)]
    region = model_matrix(np.array(list(itertools.product(*axes))), terms)

    def average_variance(extra: np.ndarray) -> float:
        f = model_matrix(np.vstack([x, extra]), terms)
        inv = np.linalg.inv(f.T @ f)
        return float(np.mean(np.einsum("ij,jk,ik->i", region, inv, region)))

    i_opt = decide(study, obs, spent=12, free=2, placement="quad_i", **lof)
    assert i_opt.points.shape == (2, 2)
    assert np.max(np.abs(i_opt.points[0] - i_opt.points[1])) > 1e-3
    fine = np.array(list(itertools.product(np.linspace(-1, 1, 41), repeat=2)))
    best = min(average_variance(g[None, :]) for g in fine)
    assert average_variance(i_opt.points[:1]) < average_variance(ei.points)
    assert average_variance(i_opt.points[:1]) <= 1.02 * best

    for placement in ("quad_d", "quad_i"):  # one_se keeps the GP for this draw
        np.testing.assert_array_equal(
            decide(study, obs, spent=12, free=1, placement=placement).points,
            decide(study, obs, spent=12, free=1).points)
