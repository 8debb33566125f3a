"""A results table is read by one column rule and checked against the declared design.

Golden case: Myers, Montgomery & Anderson-Cook, Response Surface Methodology (3rd ed.),
Table 7.6, a CCD in two blocks with text block labels (see chemreact.py for the reference
numbers and the R commands that give them).
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from chemreact import (
    BLOCK,
    BLOCK_EFFECT_B1,
    COEF,
    EIGENVALUES,
    LOF_DF,
    PURE_ERROR_DF,
    R2_AFTER_BLOCKS,
    R2_BLOCKS_IN_MODEL,
    R2_UNBLOCKED,
    SS_BLOCK,
    SS_RESIDUAL,
    STATIONARY,
    study_doc,
    write_table,
)

from solver.data import ResultsTable, read_results
from solver.errors import InputError, ModelError
from solver.rsm import ResponseAnalysis, analyze_response
from solver.study import study_from_mapping


def _analyse(
    tmp_path: Path, doc: dict[str, Any] | None = None, **table: Any
) -> tuple[ResultsTable, ResponseAnalysis]:
    study = study_from_mapping(doc or study_doc())
    t = read_results(write_table(tmp_path / "t.csv", **table), study)
    return t, analyze_response(study, t, "yield_pct")


@pytest.mark.parametrize("header", ["Block", "BLOCK", " block ", "block"])
def test_a_block_column_is_found_whatever_its_case_and_spacing(
    tmp_path: Path, header: str
) -> None:
    table, a = _analyse(tmp_path, block_header=header)
    assert table.block_labels == ("B1", "B2")
    coef = {r.term: r.estimate for r in a.coefficients}
    for term, value in COEF.items():
        assert coef[term] == pytest.approx(value, abs=1e-11)
    rows = {r.source: r for r in a.anova}
    assert rows["Block"].sum_sq == pytest.approx(SS_BLOCK, abs=1e-10)
    assert rows["Residual"].sum_sq == pytest.approx(SS_RESIDUAL, abs=1e-11)
    assert rows["Residual"].df == 7
    assert rows["Lack of Fit"].df == LOF_DF and rows["Pure Error"].df == PURE_ERROR_DF
    assert a.statistics.r2 == pytest.approx(R2_AFTER_BLOCKS, abs=1e-12)
    assert a.statistics.r2_blocks_in_model == pytest.approx(R2_BLOCKS_IN_MODEL, abs=1e-12)
    effects = {e.block: e.effect for e in a.block_effects}
    assert effects == pytest.approx({"B1": BLOCK_EFFECT_B1, "B2": -BLOCK_EFFECT_B1}, abs=1e-11)
    assert [e.runs for e in a.block_effects] == [7, 7]
    c = a.canonical
    assert c is not None and c.stationary_coded is not None
    np.testing.assert_allclose(c.stationary_coded, STATIONARY, atol=1e-11)
    np.testing.assert_allclose(sorted(c.eigenvalues), EIGENVALUES, atol=1e-11)
    assert c.nature == "maximum"
    assert not [w for w in a.warnings if w.code == "design_mismatch"]


def test_without_blocks_the_fit_is_the_one_the_block_column_used_to_get(tmp_path: Path) -> None:
    """What a ``Block`` column silently gave before it was read: R^2 0.28, not 0.993."""
    _, a = _analyse(tmp_path, study_doc(blocks=1), block_header=None)
    assert a.statistics.r2 == pytest.approx(R2_UNBLOCKED, abs=1e-12)
    assert a.block_effects == []


def test_two_columns_matching_block_are_refused(tmp_path: Path) -> None:
    p = write_table(tmp_path / "t.csv")
    text = p.read_text().splitlines()
    text[0] += ",block"
    text[1:] = [line + ",1" for line in text[1:]]
    p.write_text("\n".join(text) + "\n")
    with pytest.raises(InputError, match=r"\['Block', 'block'\] all match 'block'"):
        read_results(p, study_from_mapping(study_doc()))


def test_factor_and_response_columns_follow_the_same_rule(tmp_path: Path) -> None:
    p = write_table(tmp_path / "t.csv")
    p.write_text(p.read_text().replace("time,temperature", "Time,TEMPERATURE", 1)
                 .replace("yield_pct", "Yield Pct", 1))
    t = read_results(p, study_from_mapping(study_doc()))
    assert t.responses["yield_pct"][0] == 80.5
    assert t.run_ids[:2] == ["1", "2"]


def test_declared_blocks_without_a_block_column_are_refused(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="declares 2 blocks but the table has no block column"):
        _analyse(tmp_path, block_header=None)


def test_an_unblocked_study_with_blocked_data_is_refused(tmp_path: Path) -> None:
    doc = study_doc(blocks=1)
    with pytest.raises(InputError, match=r"declares 1 block\(s\) but .* has 2 \(B1, B2\)") as e:
        _analyse(tmp_path, doc)
    assert e.value.field == "results.Block"


def test_a_different_number_of_blocks_is_refused(tmp_path: Path) -> None:
    labels = BLOCK[:10] + ["B3"] * 4
    with pytest.raises(InputError, match=r"declares 2 block\(s\) .* has 3 \(B1, B2, B3\)"):
        _analyse(tmp_path, blocks=labels)


def test_fewer_centre_runs_than_declared_are_reported(tmp_path: Path) -> None:
    _, a = _analyse(tmp_path, rows=slice(0, 13))  # the last axial point left out
    msgs = [w.message for w in a.warnings if w.code == "design_mismatch"]
    assert any("1 of the declared central_composite design's 14 points have no run" in m
               for m in msgs), msgs
    _, a = _analyse(tmp_path, doc=study_doc(center_points=8, axial_center_points=4))
    msgs = [w.message for w in a.warnings if w.code == "design_mismatch"]
    assert msgs == ["yield_pct: the table has 6 centre run(s), the declared "
                    "central_composite design 8"]


def test_a_table_that_does_not_follow_the_design_says_so(tmp_path: Path) -> None:
    """Only block B1 (the factorial and its centre runs) against the declared CCD: nothing
    is missing, the table just lacks the axial points (it used to blame missing runs)."""
    doc = study_doc(blocks=1, center_points=3)
    with pytest.raises(ModelError) as e:
        _analyse(tmp_path, doc, block_header=None, rows=slice(0, 7))
    msg = e.value.message
    assert "missing" not in msg
    assert "the table's 7 runs cannot estimate B^2 of the quadratic model" in msg
    assert "declared central_composite design can" in msg
    assert "4 of the declared central_composite design's 11 points have no run" in msg


def test_a_run_beyond_the_axial_reach_names_that_limit(tmp_path: Path) -> None:
    doc = study_doc()
    p = write_table(tmp_path / "t.csv")
    p.write_text(p.read_text().replace("92.07", "93.5", 1))
    with pytest.raises(InputError) as e:
        read_results(p, study_from_mapping(doc))
    assert e.value.field == "results.time"
    assert e.value.message == (
        "line 12: 93.5 min is outside the design's axial reach 77.9289..92.0711 min "
        "(coded +/-1.41421 around 80..90)")


def test_an_empty_unit_leaves_no_double_space(tmp_path: Path) -> None:
    doc = study_doc(placement="face_centred")
    doc["factors"][0]["unit"] = ""
    p = write_table(tmp_path / "t.csv")
    with pytest.raises(InputError) as e:
        read_results(p, study_from_mapping(doc))
    assert e.value.message == "line 12: 92.07 is outside the study's range 80..90"


def test_demdoe_run_writes_each_run_s_block(tmp_path: Path) -> None:
    """``demdoe run`` writes the results table it analyses: a blocked study's blocks must be
    in it, or the analysis would refuse it (it used to fit it unblocked, silently)."""
    from solver.cli.dem_commands import _write_results
    from solver.design import build_design

    study = study_from_mapping(study_doc())
    design = build_design(study).in_run_order()
    rows = [{"run": int(design.run_order[i]), "block": int(design.block[i]),
             "actual": {f.name: float(design.actual[i, j]) for j, f in enumerate(study.factors)},
             "dir": tmp_path / f"run{i}",
             "result": {"status": "completed", "responses": {"y": 80.0 + i % 5}}}
            for i in range(design.n_runs)]

    sim = SimpleNamespace(responses={"yield_pct": "y"})  # study name -> simulated name
    _write_results(tmp_path / "results.csv", study, sim, rows)
    table = read_results(tmp_path / "results.csv", study)
    assert table.block_labels == ("1", "2")
    assert table.blocks is not None
    by_run = dict(zip(table.run_ids, table.blocks.tolist(), strict=True))
    assert by_run == {str(r["run"]): r["block"] for r in rows}


def test_confirmation_measurements_follow_the_same_column_rule(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], reference_study_path: Path,
    reference_results_path: Path,
) -> None:
    """``demdoe confirm --measured``: a column ``R1 Chopping Rate Pct`` is the study's
    ``R1_chopping_rate_pct`` (an exact-name lookup skipped it, and the response went
    unconfirmed without a word)."""
    import json

    from solver.cli.main import main

    src = Path(reference_study_path).parent / "reference_field_validation.csv"
    measured = tmp_path / "field.csv"
    measured.write_text(src.read_text().replace("R1_chopping_rate_pct", "R1 Chopping Rate Pct"))
    code = main(["confirm", str(reference_study_path), "--results", str(reference_results_path),
                 "--at", "rotor_speed=2000", "--at", "forward_speed=0.87", "--at",
                 "clearance=10.5", "--runs", "5", "--measured", str(measured), "--json"])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["responses"]["chopping_rate"]["measured_n"] == 5


def test_blocks_labelled_differently_from_the_design_are_reported(tmp_path: Path) -> None:
    """Axial runs 11 and 12 put in the factorial block: the block count agrees, the grouping
    does not."""
    labels = list(BLOCK)
    labels[10] = labels[11] = "B1"
    _, a = _analyse(tmp_path, blocks=labels)
    msgs = [w.message for w in a.warnings if w.code == "design_mismatch"]
    assert msgs == ["yield_pct: the table's block 'B1' holds points of the declared "
                    "central_composite design's blocks [1, 2]"]


def test_the_cli_refuses_a_disagreement_on_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import yaml

    from solver.cli.main import main

    study = tmp_path / "study.yaml"
    study.write_text(yaml.safe_dump(study_doc()))
    table = write_table(tmp_path / "t.csv", block_header=None)
    assert main(["analyze", str(study), "--results", str(table)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("demdoe analyze: error: results: the study declares 2 blocks but the "
                          "table has no block column")
