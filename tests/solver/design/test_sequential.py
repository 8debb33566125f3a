"""Sequential response-surface practice: curvature test, fractions, fold-over, CCD
completion, D-optimal augmentation and steepest ascent, against Montgomery's textbook example
and independent fits (statsmodels)."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import statsmodels.formula.api as smf

from solver.cli.main import main
from solver.data.results import ResultsTable, read_results
from solver.design import build_design
from solver.design.ccd_completion import complete_to_ccd
from solver.design.curvature import curvature_test
from solver.design.d_optimal import _logdet, _rows, candidate_set, d_optimal_augment
from solver.design.foldover import fold_over
from solver.design.steepest import new_box, steepest_path
from solver.errors import InputError
from solver.rsm import analyze_response
from solver.rsm.fit import fit_terms
from solver.rsm.terms import model_matrix, model_terms
from solver.study import Study, study_from_mapping

MakeStudy = Callable[..., Study]

# Montgomery, Design and Analysis of Experiments, 8th ed. (Wiley 2013), Example 11.1,
# Table 11.1: yield vs reaction time (30..40 min) and temperature (150..160 F), a 2^2
# factorial with 5 centre points. Table 11.2 / text: ybar_F 40.425, ybar_C 40.46,
# SS_pure quadratic 0.0027, MS_E 0.0430 on 4 df, F 0.063; first-order model
# y = 40.44 + 0.775 x1 + 0.325 x2; path step Delta x2 = 0.42 per Delta x1 = 1 (5 min, 2 F).
MONTGOMERY = [
    (30, 150, 39.3), (30, 160, 40.0), (40, 150, 40.9), (40, 160, 41.5),
    (35, 155, 40.3), (35, 155, 40.5), (35, 155, 40.7), (35, 155, 40.2), (35, 155, 40.6),
]


def _montgomery(tmp_path: Path) -> tuple[Study, ResultsTable, Path, Path]:
    study = study_from_mapping({
        "name": "montgomery-11-1",
        "factors": [{"name": "time", "low": 30, "high": 40},
                    {"name": "temperature", "low": 150, "high": 160}],
        "design": {"type": "full_factorial", "center_points": 5, "randomize": False},
        "responses": [{"name": "yield_", "column": "yield", "goal": "maximize"}],
    })
    csv_path = tmp_path / "mont.csv"
    csv_path.write_text("run,time,temperature,yield\n" + "".join(
        f"{i + 1},{a},{b},{y}\n" for i, (a, b, y) in enumerate(MONTGOMERY)))
    yaml_path = tmp_path / "mont.yaml"
    import yaml
    yaml_path.write_text(yaml.safe_dump(study.model_dump(mode="json", exclude_unset=True)))
    return study, read_results(csv_path, study), csv_path, yaml_path


def test_curvature_test_matches_montgomery_and_an_indicator_regression(tmp_path: Path) -> None:
    _, table, _, _ = _montgomery(tmp_path)
    t = curvature_test(table.coded, table.responses["yield_"], response="yield_")
    assert t.mean_factorial == pytest.approx(40.425)
    assert t.mean_center == pytest.approx(40.46)
    assert t.sum_sq == pytest.approx(0.0027, abs=5e-5)
    assert t.pure_error_sum_sq == pytest.approx(0.1720) and t.pure_error_df == 4
    assert t.f == pytest.approx(0.063, abs=5e-4)
    # independent: OLS with the interaction and a centre-point indicator; its t^2 is F
    df = pd.DataFrame(table.coded, columns=["x1", "x2"])
    df["y"] = table.responses["yield_"]
    df["c"] = (np.abs(df.x1) + np.abs(df.x2) == 0).astype(float)
    ols = smf.ols("y ~ x1 * x2 + c", df).fit()
    assert ols.tvalues["c"] ** 2 == pytest.approx(t.f, rel=1e-9)
    assert ols.pvalues["c"] == pytest.approx(t.p, rel=1e-9)
    assert t.t == pytest.approx(-ols.tvalues["c"], rel=1e-9)  # ybar_F - ybar_C vs c's sign


def test_curvature_is_found_when_the_response_bends(make_study: MakeStudy) -> None:
    study = make_study(3, type="full_factorial", center_points=4, randomize=False)
    d = build_design(study)
    rng = np.random.default_rng(3)
    y = 10 + d.coded[:, 0] - 2.0 * (d.coded**2).sum(axis=1) + rng.normal(0, 0.1, d.n_runs)
    t = curvature_test(d.coded, y)
    assert t.significant() and t.p < 1e-4
    flat = 10 + d.coded[:, 0] + rng.normal(0, 0.1, d.n_runs)
    assert not curvature_test(d.coded, flat).significant(0.001)


def test_curvature_needs_a_factorial_with_centre_points(make_study: MakeStudy) -> None:
    d = build_design(make_study(3, type="box_behnken"))
    with pytest.raises(InputError, match="neither a corner nor the centre"):
        curvature_test(d.coded, np.ones(d.n_runs))


def test_fraction_with_generators_is_montgomerys_2_5_2(make_study: MakeStudy) -> None:
    d = build_design(make_study(5, type="fractional_factorial", generators=["D = AB", "E=AC"],
                                center_points=2, randomize=False))
    assert d.n_runs == 10
    assert any("resolution III" in n and "I = ABD = ACE = BCDE" in n for n in d.notes)
    x = d.coded[:8]
    np.testing.assert_array_equal(x[:, 3], x[:, 0] * x[:, 1])
    np.testing.assert_array_equal(x[:, 4], x[:, 0] * x[:, 2])
    half = build_design(make_study(4, type="fractional_factorial"))
    assert half.n_runs == 8 and any("resolution IV" in n for n in half.notes)


@pytest.mark.parametrize("gens, match", [
    (["D = AX"], "unknown factor symbols"), (["D = A"], "two or more"),
    (["D = AB", "D = AC"], "same factor"), (["D AB"], "cannot read"),
])
def test_bad_generators_are_refused(make_study: MakeStudy, gens: list[str], match: str) -> None:
    with pytest.raises(InputError, match=match):
        build_design(make_study(4, type="fractional_factorial", generators=gens))


def _table(study: Study, coded: np.ndarray, y: np.ndarray,
           blocks: np.ndarray | None = None) -> ResultsTable:
    from solver.design.coding import to_actual

    return ResultsTable([str(i + 1) for i in range(len(coded))], to_actual(coded, study.factors),
                        coded, {r.name: y for r in study.responses}, blocks)


def test_full_foldover_frees_main_effects_from_two_factor_interactions(
    make_study: MakeStudy,
) -> None:
    study = make_study(5, type="fractional_factorial", generators=["D = AB", "E = AC"],
                       randomize=False, responses=[{"name": "y"}])
    d = build_design(study)
    aug = fold_over(study, _table(study, d.coded, np.zeros(d.n_runs)))
    assert len(aug.added) == 8 and set(aug.added_block.tolist()) == {2}
    x = aug.combined
    main_cols = model_matrix(x, model_terms(5, "linear"))[:, 1:]
    two_fi = model_matrix(x, [t for t in model_terms(5, "2fi") if sum(t) == 2])
    assert np.abs(main_cols.T @ two_fi).max() == 0  # resolution IV: mains clear of 2FIs
    before = model_matrix(d.coded, model_terms(5, "linear"))[:, 1:]
    assert np.abs(before.T @ model_matrix(d.coded, [(1, 1, 0, 0, 0)])).max() > 0  # D = AB
    block = np.where(np.arange(16) < 8, 1.0, -1.0)
    assert np.abs(main_cols.T @ block).max() == 0
    one = fold_over(study, _table(study, d.coded, np.zeros(d.n_runs)), factor="x1")
    np.testing.assert_array_equal(one.added[:, 0], -d.coded[:, 0])
    np.testing.assert_array_equal(one.added[:, 1:], d.coded[:, 1:])


def test_ccd_completion_is_the_blocked_ccd_and_its_block_is_in_the_anova(
    make_study: MakeStudy,
) -> None:
    study = make_study(3, type="full_factorial", center_points=4, randomize=False,
                       responses=[{"name": "y", "goal": "maximize"}])
    d = build_design(study)
    rng = np.random.default_rng(11)

    def truth(x: np.ndarray) -> np.ndarray:
        return 50 + 2 * x[:, 0] - x[:, 1] + 0.5 * x[:, 0] * x[:, 2] - 3 * x[:, 0] ** 2 \
            - 1.5 * x[:, 2] ** 2

    y1 = truth(d.coded) + rng.normal(0, 0.3, d.n_runs)
    aug = complete_to_ccd(study, _table(study, d.coded, y1))
    a = aug.study.design.alpha
    assert isinstance(a, float)
    # orthogonal blocking (Box & Hunter): alpha^2 = F (2k + n_ca) / (2 (F + n_cf))
    assert a == pytest.approx(np.sqrt(8 * (6 + 4) / (2 * (8 + 4))))
    assert Counter(aug.added_type) == {"axial": 6, "center": 4}
    rebuilt = build_design(aug.study)
    blocks_all = np.concatenate([aug.existing_block, aug.added_block]).tolist()
    rebuilt_runs = Counter((int(b), *np.round(r, 9)) for b, r in zip(
        rebuilt.block.tolist(), rebuilt.coded, strict=True))
    combined_runs = Counter((int(b), *np.round(r, 9)) for b, r in zip(
        blocks_all, aug.combined, strict=True))
    assert rebuilt_runs == combined_runs
    # second block made later, shifted by +4
    y2 = truth(aug.added) + 4.0 + rng.normal(0, 0.3, len(aug.added))
    x = aug.combined
    y = np.concatenate([y1, y2])
    blocks = np.concatenate([aug.existing_block, aug.added_block])
    table = _table(aug.study, x, y, blocks)
    res = analyze_response(aug.study, table, "y")
    rows = {r.source: r for r in res.anova}
    assert "Block" in rows and rows["Block"].df == 1
    df = pd.DataFrame(x, columns=["a", "b", "c"]).assign(y=y, blk=blocks)
    ols = smf.ols("y ~ C(blk, Sum) + (a + b + c) ** 2 + I(a**2) + I(b**2) + I(c**2)", df).fit()
    import statsmodels.api as sm
    seq = sm.stats.anova_lm(ols, typ=1)
    assert rows["Block"].sum_sq == pytest.approx(seq.loc["C(blk, Sum)", "sum_sq"], rel=1e-9)
    assert res.model.coefficients[1] == pytest.approx(ols.params["a"], rel=1e-9)
    # orthogonal blocking: the model's coefficients do not depend on the block column
    unblocked = fit_terms(x, y, model_terms(3, "quadratic"))
    np.testing.assert_allclose(unblocked.term_coef[1:], res.model.coefficients[1:], atol=1e-9)
    assert abs(res.model.coefficients[0] - unblocked.term_coef[0]) < 1.0  # only the mean moves


def test_ccd_completion_refuses_what_is_not_the_ccd_cube(make_study: MakeStudy) -> None:
    study = make_study(4, type="fractional_factorial", generators=["D = ABC"], center_points=2,
                       responses=[{"name": "y"}])
    d = build_design(study)
    with pytest.raises(InputError, match="not the CCD's cube"):
        complete_to_ccd(study, _table(study, d.coded, np.zeros(d.n_runs)))


def test_d_optimal_augmentation_beats_random_picks_and_estimates_the_model(
    make_study: MakeStudy,
) -> None:
    study = make_study(3, type="full_factorial", center_points=2, responses=[{"name": "y"}])
    d = build_design(study)
    table = _table(study, d.coded, np.zeros(d.n_runs))
    aug = d_optimal_augment(study, table, runs=6, model="quadratic", seed=2)
    assert aug.quality_before is not None and aug.quality_before.aliased  # squares aliased
    assert not aug.quality_after.aliased and aug.quality_after.n_runs == 16
    terms = model_terms(3, "quadratic")
    blocks = np.concatenate([np.ones(d.n_runs), np.full(6, 2)]).astype(np.int64)
    found = _logdet(_rows(aug.combined, terms, blocks, (1, 2)))
    cand = candidate_set(3, seed=0)
    rng = np.random.default_rng(0)
    random_best = max(
        _logdet(_rows(np.vstack([d.coded, cand[rng.choice(len(cand), 6, replace=False)]]),
                      terms, blocks, (1, 2)))
        for _ in range(300)
    )
    assert found >= random_best - 1e-9
    with pytest.raises(InputError, match="cannot estimate the rest"):
        d_optimal_augment(study, table, runs=1)


def test_steepest_ascent_follows_montgomerys_path(tmp_path: Path) -> None:
    study, table, _, _ = _montgomery(tmp_path)
    path = steepest_path(study, table, steps=12)
    np.testing.assert_allclose(path.coefficients, [0.775, 0.325], atol=1e-9)
    assert path.step_coded[0] == pytest.approx(1.0)
    assert path.step_coded[1] == pytest.approx(0.42, abs=0.005)
    assert path.actual[10, 0] == pytest.approx(85.0)
    assert path.actual[10, 1] == pytest.approx(155 + 10 * 5 * 0.325 / 0.775)
    assert np.all(np.diff(path.predicted) > 0)
    box = new_box(study, {"time": 85.0, "temperature": 175.0})
    assert [(f["low"], f["high"]) for f in box["factors"]] == [(80.0, 90.0), (170.0, 180.0)]
    down = study.model_copy(update={"responses": (study.responses[0].model_copy(
        update={"goal": study.responses[0].goal.__class__("minimize")}),)})
    np.testing.assert_allclose(steepest_path(down, table).step_coded, -path.step_coded)


def test_cli_sequential_commands(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _, _, csv_path, yaml_path = _montgomery(tmp_path)
    assert main(["curvature", str(yaml_path), "--results", str(csv_path)]) == 0
    assert "0.06331" in capsys.readouterr().out
    out_csv, out_study = tmp_path / "ccd.csv", tmp_path / "ccd.yaml"
    assert main(["augment", str(yaml_path), "--results", str(csv_path), "--to", "ccd",
                 "--out", str(out_csv), "--study-out", str(out_study)]) == 0
    capsys.readouterr()
    from solver.study import load_study
    ccd = load_study(out_study)
    table = read_results(out_csv, ccd)  # the axial runs are inside the new study's range
    assert len(table.run_ids) == 18 and int(np.isnan(table.responses["yield_"]).sum()) == 9
    assert main(["augment", str(yaml_path), "--results", str(csv_path), "--to",
                 "d-optimal"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--runs" in err
    assert main(["augment", str(yaml_path), "--results", str(csv_path), "--to", "foldover"]) == 2
    assert "already its own fold-over" in capsys.readouterr().err
    new = tmp_path / "box2.yaml"
    assert main(["steepest", str(yaml_path), "--results", str(csv_path), "--centre-at", "10",
                 "--study-out", str(new)]) == 0
    assert load_study(new).factors[0].low == pytest.approx(80.0)
    path_csv = tmp_path / "path.csv"
    path_csv.write_text("time,temperature,yield\n40,157,41.0\n85,175,80.3\n90,177,76.2\n")
    assert main(["steepest", str(yaml_path), "--results", str(csv_path), "--path-results",
                 str(path_csv), "--json"]) == 0
    assert '"centre"' in capsys.readouterr().out


