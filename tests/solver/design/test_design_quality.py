"""Design quality cross-checked against statsmodels, direct numpy and hand formulas."""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Callable

import numpy as np
import pytest
import statsmodels.api as sm
from statsmodels.stats.outliers_influence import OLSInfluence, variance_inflation_factor

from solver.design import DesignQuality, Region, build_design, design_quality, quality_region
from solver.rsm.terms import Term, model_matrix, model_terms
from solver.study import Study

MakeStudy = Callable[..., Study]


def _vifs(q: DesignQuality) -> list[float]:
    out = [v for v in q.vif.values() if v is not None]
    assert len(out) == len(q.vif)
    return out


def _irregular_design() -> np.ndarray:
    """A lopsided 3-level subset: correlated columns, so VIFs are well above 1."""
    grid = np.array(list(itertools.product((-1.0, 0.0, 1.0), repeat=3)))
    keep = np.random.default_rng(11).choice(len(grid), size=16, replace=False)
    return np.vstack([grid[keep], [[1.0, 1.0, 0.5], [0.5, 1.0, 1.0]]])


def _designs(make_study: MakeStudy) -> list[np.ndarray]:
    return [
        build_design(make_study(3, type="box_behnken", center_points=5)).coded,
        build_design(make_study(3)).coded,
        build_design(make_study(3, placement="face_centred", center_points=2)).coded,
        _irregular_design(),
    ]


def test_vif_matches_statsmodels(make_study: MakeStudy) -> None:
    terms = model_terms(3, "quadratic")
    for coded in _designs(make_study):
        q = design_quality(coded, terms)
        x = model_matrix(coded, terms)
        ref = [variance_inflation_factor(x, j) for j in range(1, x.shape[1])]
        np.testing.assert_allclose(_vifs(q), ref, rtol=1e-9)
    assert max(_vifs(design_quality(_irregular_design(), terms))) > 1.5


def test_vif_without_intercept_matches_statsmodels() -> None:
    terms: list[Term] = [t for t in model_terms(3, "quadratic") if any(t)]
    coded = _irregular_design()
    q = design_quality(coded, terms)
    x = model_matrix(coded, terms)
    # no intercept: the uncentred R^2 (Marquardt), statsmodels without standardising
    ref = [variance_inflation_factor(x, j, standardize=False) for j in range(x.shape[1])]
    np.testing.assert_allclose(_vifs(q), ref, rtol=1e-9)


def test_reference_bbd_vif_as_design_expert_prints_it(make_study: MakeStudy) -> None:
    q = design_quality(build_design(make_study(3, type="box_behnken", center_points=5)).coded,
                       model_terms(3, "quadratic"))
    assert {k: round(v, 2) for k, v in q.vif.items() if v is not None} == {
        "A": 1.0, "B": 1.0, "C": 1.0, "AB": 1.0, "AC": 1.0, "BC": 1.0,
        "A^2": 1.01, "B^2": 1.01, "C^2": 1.01,
    }


def test_d_efficiency_leverage_condition_against_direct_computation(
    make_study: MakeStudy,
) -> None:
    terms = model_terms(3, "quadratic")
    for coded in _designs(make_study):
        q = design_quality(coded, terms)
        x = model_matrix(coded, terms)
        n, p = x.shape
        xtx = x.T @ x
        assert q.d_efficiency == pytest.approx(100 * np.linalg.det(xtx) ** (1 / p) / n, rel=1e-9)
        assert q.condition_number == pytest.approx(np.linalg.cond(xtx), rel=1e-6)
        y = np.random.default_rng(0).standard_normal(n)
        hat = OLSInfluence(sm.OLS(y, x).fit()).hat_matrix_diag
        np.testing.assert_allclose(q.leverage, hat, atol=1e-12)
        assert sum(q.leverage) == pytest.approx(p)


def test_first_order_factorial_is_100_percent_efficient() -> None:
    coded = np.array(list(itertools.product((-1.0, 1.0), repeat=2)))
    q = design_quality(coded, model_terms(2, "linear"), n_points=20000, seed=1)
    assert q.d_efficiency == pytest.approx(100.0)
    # SPV(x) = 1 + x1^2 + x2^2 on the unit square: min 1, max 3 = p, mean 1 + 2/3
    assert q.spv_min == pytest.approx(1.0)
    assert q.spv_max == pytest.approx(3.0)
    assert q.spv_mean == pytest.approx(5 / 3, abs=0.02)
    assert q.g_efficiency == pytest.approx(100.0)
    assert q.warnings == []


def test_sphere_region_for_a_rotatable_ccd(make_study: MakeStudy) -> None:
    s = make_study(2, center_points=5)
    region = quality_region(s)
    assert region.shape == "sphere" and region.radius == pytest.approx(math.sqrt(2))
    d = build_design(s)
    q = design_quality(d.coded, model_terms(2, "quadratic"), region=region)
    # for a rotatable design the extremes are at the centre or on the outer sphere
    x = model_matrix(d.coded, model_terms(2, "quadratic"))
    inv = np.linalg.inv(x.T @ x)
    f = model_matrix(np.array([[0.0, 0.0], [math.sqrt(2), 0.0]]), model_terms(2, "quadratic"))
    spv_centre, spv_edge = (13 * np.einsum("ij,jk,ik->i", f, inv, f)).tolist()
    assert q.spv_max == pytest.approx(max(spv_centre, spv_edge), rel=1e-9)
    assert q.spv_min <= min(spv_centre, spv_edge) + 1e-9
    assert q.spv_max is not None
    assert q.g_efficiency == pytest.approx(100 * 6 / q.spv_max)


def test_quality_regions(make_study: MakeStudy) -> None:
    def region(**kw: object) -> tuple[str, float]:
        r = quality_region(make_study(**kw))
        return r.shape, round(r.radius, 9)

    assert region(k=3, type="box_behnken") == ("sphere", round(math.sqrt(2), 9))
    assert region(k=6, type="box_behnken") == ("sphere", round(math.sqrt(3), 9))
    assert region(k=4) == ("sphere", 2.0)  # alpha = sqrt(k) = 2
    assert region(k=3) == ("sphere", round(math.sqrt(3), 9))  # corners beyond alpha 1.68
    assert region(k=3, placement="face_centred") == ("cube", 1.0)
    assert region(k=3, type="full_factorial") == ("cube", 1.0)
    alpha = build_design(make_study(3, alpha="orthogonal")).alpha
    # a circumscribed CCD is judged on the sphere through its outermost runs whatever its
    # alpha: the cube [-alpha, alpha]^3 would add corners no run comes near
    assert region(k=3, alpha="orthogonal") == (
        "sphere", round(max(alpha or 0, math.sqrt(3)), 9)
    )


@pytest.mark.parametrize(("k", "kind"), [(k, "box_behnken") for k in range(3, 8)]
                         + [(k, "central_composite") for k in range(2, 9)])
def test_g_efficiency_at_most_100_on_the_design_region(
    make_study: MakeStudy, k: int, kind: str
) -> None:
    s = make_study(k, type=kind)
    q = design_quality(build_design(s).coded, model_terms(k, "quadratic"),
                       region=quality_region(s), n_points=500)
    assert q.g_efficiency is not None and 0 < q.g_efficiency <= 100 + 1e-9
    assert not any("outside" in w for w in q.warnings)


def test_runs_outside_a_given_region_are_warned(make_study: MakeStudy) -> None:
    d = build_design(make_study(3))
    q = design_quality(d.coded, model_terms(3, "quadratic"), region=Region("cube", 1.0))
    assert any("6 run(s) lie outside" in w for w in q.warnings)


def test_aliased_terms_are_reported_not_crashed() -> None:
    coded = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))
    q = design_quality(coded, model_terms(3, "quadratic"))
    assert q.aliased == ["A^2", "B^2", "C^2"]  # each equals the intercept column
    assert q.d_efficiency == 0.0 and q.spv_max is None
    assert any("aliased" in w for w in q.warnings)
    json.dumps(q.to_dict(), allow_nan=False)


def test_leverage_one_is_warned() -> None:
    coded = np.array(list(itertools.product((-1.0, 1.0), repeat=2)))
    q = design_quality(coded, model_terms(2, "2fi"))
    np.testing.assert_allclose(q.leverage, 1.0)
    assert any("leverage 1" in w for w in q.warnings)
    assert any("no residual degrees of freedom" in w for w in q.warnings)


def test_to_dict_is_json(make_study: MakeStudy) -> None:
    s = make_study(3, type="box_behnken")
    q = design_quality(build_design(s).coded, model_terms(3, "quadratic"),
                       region=quality_region(s), symbols=s.symbols())
    out = json.loads(json.dumps(q.to_dict(), allow_nan=False))
    assert out["terms"][:4] == ["Intercept", "A", "B", "C"]
    assert set(out["scaled_prediction_variance"]) == {"min", "mean", "max", "region"}
    assert len(out["leverage"]) == 15


def test_prediction_variance_from_the_region_cache_is_the_fresh_one_bit_for_bit(
    make_study: MakeStudy,
) -> None:
    """The region's points' model matrices are kept between judgements (a preview's CPU):
    the SPV figures equal, exactly, those of the model matrix of all points stacked and
    computed afresh, on the first judgement and on the cached ones, for the cube and the
    sphere, a design with runs outside the region and one without."""
    from solver.design.quality import (
        _judged,
        _region_sample,
        in_region,
        region_points,
        scaled_prediction_variance,
    )

    cases = [(d, "quadratic", Region("cube", 1.0)) for d in _designs(make_study)]
    cases += [(build_design(make_study(3, type="box_behnken")).coded, "quadratic",
               Region("sphere", math.sqrt(2.0))),
              (_irregular_design(), "2fi", Region("sphere", 1.0))]  # runs outside
    _region_sample.cache_clear()
    for coded, order, region in cases * 2:  # the second pass all from the cache
        terms = model_terms(coded.shape[1], order)
        _judged.cache_clear()  # judged anew (not the kept judgement), from the region cache
        q = design_quality(coded, terms, region=region)
        uniform, special = region_points(region, coded.shape[1], n_points=4000, seed=0)
        points = np.vstack([special, coded[in_region(coded, region)]])
        spv_u = scaled_prediction_variance(coded, terms, uniform)
        spv_all = np.concatenate([spv_u, scaled_prediction_variance(coded, terms, points)])
        assert (q.spv_min, q.spv_mean, q.spv_max) == (
            float(spv_all.min()), float(spv_u.mean()), float(spv_all.max()))
    assert _region_sample.cache_info().hits >= len(cases)


def test_a_design_judged_again_is_answered_as_afresh_and_a_copy_each_time(
    make_study: MakeStudy,
) -> None:
    """Judgements are kept (solver/design/quality.py::_judged): a design judged again gives
    exactly what judging it anew gives, for several designs, models and regions, each time
    a copy (what a caller changes in one is not in the next); another design, model or
    region is judged anew."""
    from solver.design.quality import _judged

    cases = [(d, "quadratic", None) for d in _designs(make_study)]
    cases += [(build_design(make_study(3, type="box_behnken")).coded, "quadratic",
               Region("sphere", math.sqrt(2.0))),
              (_irregular_design(), "2fi", Region("sphere", 1.0))]
    _judged.cache_clear()
    for coded, order, region in cases:
        terms = model_terms(coded.shape[1], order)
        first = design_quality(coded, terms, region=region)
        first.warnings.append("changed by a caller")
        first.vif.clear()
        first.leverage[0] = -1.0
        again = design_quality(np.array(coded), list(terms), region=region)  # new objects
        _judged.cache_clear()
        fresh = design_quality(coded, terms, region=region)
        assert again.to_dict() == fresh.to_dict()
        assert "changed by a caller" not in again.warnings and again.vif
    base = build_design(make_study(3, type="box_behnken")).coded
    _judged.cache_clear()
    design_quality(base, model_terms(3, "quadratic"))
    design_quality(base, model_terms(3, "quadratic"))
    design_quality(base, model_terms(3, "2fi"))
    design_quality(base, model_terms(3, "quadratic"), region=Region("sphere", 1.5))
    design_quality(base[:-1], model_terms(3, "quadratic"))
    info = _judged.cache_info()
    assert (info.hits, info.misses) == (1, 4)
