"""Any number of blocks with any labels, and data without a standard design.

Reference numbers are R's least squares (r-base-core 4.2) on the same CSV files, with
effect (sum-to-zero) coding for blocks as Design-Expert uses:

bbd4_three_blocks.csv: Box & Behnken's (1960) four-factor design in its three orthogonal
blocks (pairs AB+CD, AD+BC, AC+BD, one centre run each), blocks labelled ``day 1`` ..
``day 3``; the response is a quadratic plus block shifts plus noise, made up once and fixed.

    d <- read.csv("bbd4_three_blocks.csv"); d$Block <- factor(d$Block)
    options(contrasts = c("contr.sum", "contr.poly"))
    m <- lm(y ~ Block + A+B+C+D + I(A*B)+I(A*C)+I(A*D)+I(B*C)+I(B*D)+I(C*D)
            + I(A^2)+I(B^2)+I(C^2)+I(D^2), data = d)
    coef(m); anova(m); sum((resid(m) / (1 - hatvalues(m)))^2)

irregular_runs.csv: 15 historical runs at irregular settings of the reference study's
factors (no design), coded A = (rotor_speed - 2000) / 200, B = (forward_speed - 1) / 0.2,
C = (clearance - 10) / 2:

    m <- lm(chop ~ A+B+C+I(A*B)+I(A*C)+I(B*C)+I(A^2)+I(B^2)+I(C^2), data = d)
    coef(m); coef(summary(m))[, 2]; summary(m)$r.squared
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from solver.data import read_results
from solver.errors import InputError
from solver.rsm import analyze_response
from solver.study import study_from_mapping

HERE = Path(__file__).resolve().parent

BBD_COEF = {"Intercept": 49.769999999999996, "A": 2.007500000000001, "B": -1.468333333333331,
            "C": 0.930833333333333, "D": 0.395000000000000, "AB": 1.107499999999996,
            "AC": 0.102500000000001, "AD": -0.137500000000001, "BC": -0.295000000000002,
            "BD": -0.187500000000000, "CD": -0.515000000000001, "A^2": -1.917916666666670,
            "B^2": -0.901666666666667, "C^2": -0.472916666666666, "D^2": -0.564166666666665}
BBD_BLOCKS = {"day 1": -0.119259259259262, "day 2": 1.367407407407409}
BBD_SS_BLOCK = 30.9770962962963
BBD_SSE = 0.745745370370366
BBD_R2_AFTER_BLOCKS = 0.993473062733737
BBD_R2_BLOCKS_IN_MODEL = 0.994865202651992
BBD_PRESS = 5.41364426645814

IRR_COEF = {"Intercept": 89.7832856381612885, "A": 3.0558319224708623, "B": 2.2499798212717774,
            "C": -1.7383590542359793, "AB": -0.1657331519108587, "AC": 0.0268566835422893,
            "BC": -0.2145071150460579, "A^2": -1.2277022462289944, "B^2": -0.4367582165442193,
            "C^2": -0.6498947271549217}
IRR_SE_A2 = 0.721443754255719
IRR_R2 = 0.991319637014223
IRR_ADJ_R2 = 0.975694983639826
IRR_PRESS = 6.63621124127552


def _four_factors(design: dict[str, Any] | None) -> dict[str, Any]:
    doc: dict[str, Any] = {
        "name": "bbd-four-factors-three-blocks",
        "factors": [{"name": n, "low": -1, "high": 1} for n in "ABCD"],
        "responses": [{"name": "y"}],
        "model": {"order": "quadratic"},
    }
    if design is not None:
        doc["design"] = design
    return doc


@pytest.mark.parametrize("design", [None, {"type": "none"}])
def test_three_blocks_with_text_labels_without_a_declared_design(
    design: dict[str, Any] | None
) -> None:
    study = study_from_mapping(_four_factors(design))
    table = read_results(HERE / "bbd4_three_blocks.csv", study)
    assert table.block_labels == ("day 1", "day 2", "day 3")
    a = analyze_response(study, table, "y")
    coef = {r.term: r.estimate for r in a.coefficients}
    assert coef == pytest.approx(BBD_COEF, abs=1e-11)
    effects = {e.block: e.effect for e in a.block_effects}
    assert effects["day 1"] == pytest.approx(BBD_BLOCKS["day 1"], abs=1e-11)
    assert effects["day 2"] == pytest.approx(BBD_BLOCKS["day 2"], abs=1e-11)
    assert effects["day 3"] == pytest.approx(-sum(BBD_BLOCKS.values()), abs=1e-11)
    rows = {r.source: r for r in a.anova}
    assert rows["Block"].df == 2
    assert rows["Block"].sum_sq == pytest.approx(BBD_SS_BLOCK, abs=1e-10)
    assert rows["Residual"].sum_sq == pytest.approx(BBD_SSE, abs=1e-11)
    assert rows["Residual"].df == 10
    assert a.statistics.r2 == pytest.approx(BBD_R2_AFTER_BLOCKS, abs=1e-12)
    assert a.statistics.r2_blocks_in_model == pytest.approx(BBD_R2_BLOCKS_IN_MODEL, abs=1e-12)
    assert a.statistics.press == pytest.approx(BBD_PRESS, abs=1e-10)
    assert not [w for w in a.warnings if w.code in ("design_mismatch", "aliased_terms")]
    doc = a.to_dict()
    assert [b["block"] for b in doc["block_effects"]] == ["day 1", "day 2", "day 3"]


def test_historical_runs_need_only_factor_ranges() -> None:
    study = study_from_mapping({
        "name": "historical-runs",
        "factors": [{"name": "rotor_speed", "low": 1800, "high": 2200, "unit": "rpm"},
                    {"name": "forward_speed", "low": 0.8, "high": 1.2, "unit": "m/s"},
                    {"name": "clearance", "low": 8, "high": 12, "unit": "cm"}],
        "responses": [{"name": "chop", "unit": "%"}],
        "model": {"order": "quadratic"},
    })
    assert study.design.type.value == "none"
    table = read_results(HERE / "irregular_runs.csv", study)
    a = analyze_response(study, table, "chop")
    coef = {r.term: r for r in a.coefficients}
    assert {t: r.estimate for t, r in coef.items()} == pytest.approx(IRR_COEF, abs=1e-10)
    assert coef["A^2"].se == pytest.approx(IRR_SE_A2, abs=1e-11)
    assert a.statistics.r2 == pytest.approx(IRR_R2, abs=1e-12)
    assert a.statistics.adj_r2 == pytest.approx(IRR_ADJ_R2, abs=1e-12)
    assert a.statistics.press == pytest.approx(IRR_PRESS, abs=1e-10)
    assert a.run_ids[0] == "h1"
    assert a.block_effects == []


def test_a_study_without_a_design_has_no_run_sheet() -> None:
    from solver.design import build_design

    study = study_from_mapping(_four_factors(None))
    with pytest.raises(InputError) as e:
        build_design(study)
    assert e.value.field == "design.type"


def test_declared_factorial_cannot_support_a_quadratic_and_says_so() -> None:
    """A design that does not support the requested model: the warning names the design."""
    study = study_from_mapping({
        "name": "factorial-asked-quadratic",
        "factors": [{"name": "a", "low": 0, "high": 1}, {"name": "b", "low": 0, "high": 1}],
        "design": {"type": "full_factorial", "center_points": 3},
        "responses": [{"name": "y"}],
        "model": {"order": "quadratic"},
    })
    from solver.data.results import results_from_rows

    pts = [(0, 0), (1, 0), (0, 1), (1, 1), (0.5, 0.5), (0.5, 0.5), (0.5, 0.5)]
    ys = [1.0, 2.1, 2.9, 5.2, 2.6, 2.4, 2.5]
    rows = [{"a": str(a), "b": str(b), "y": str(y)} for (a, b), y in zip(pts, ys, strict=True)]
    table = results_from_rows(["a", "b", "y"], rows, study)
    a = analyze_response(study, table, "y")
    aliased = [w.message for w in a.warnings if w.code == "aliased_terms"]
    assert aliased == ["y: the declared full_factorial design cannot estimate B^2 separately "
                       "from the other terms (aliased); they were left out of the quadratic "
                       "model"]


def test_the_same_runs_declared_as_a_blocked_box_behnken() -> None:
    study = study_from_mapping(_four_factors({"type": "box_behnken", "blocks": 3,
                                              "center_points": 3}))
    table = read_results(HERE / "bbd4_three_blocks.csv", study)
    a = analyze_response(study, table, "y")
    assert not [w for w in a.warnings if w.code == "design_mismatch"]
    coef = {r.term: r.estimate for r in a.coefficients}
    assert coef == pytest.approx(BBD_COEF, abs=1e-11)


def test_the_report_names_no_design_and_no_run_order(tmp_path: Path) -> None:
    from solver import pipeline
    from solver.report.header import design_line

    study = study_from_mapping(_four_factors(None))
    table = read_results(HERE / "bbd4_three_blocks.csv", study)
    doc = pipeline.analysis_document(study, pipeline.analyze(study, table))
    line = design_line(study, doc)
    assert line.startswith("Design: none declared")
    assert "run order" not in line
