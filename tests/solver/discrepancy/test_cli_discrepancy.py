"""``demdoe discrepancy``: the JSON contract, the report, and bad input as one line, exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from solver.backends.synthetic import SyntheticBackend
from solver.cli.main import main
from solver.design import build_design
from solver.discrepancy import Options, investigate, read_measured
from solver.discrepancy.hidden import random_settings, trials_csv
from solver.discrepancy.search import DEFAULT_SEARCH, SEARCHES
from solver.report.formatting import fmt_num
from solver.study import Study
from tests.solver.discrepancy.conftest import EXAMPLES, NOISE

STUDY = str(EXAMPLES / "synthetic_chopper_study.yaml")


@pytest.fixture()
def measured(tmp_path: Path, synthetic_study: Study, synthetic: SyntheticBackend) -> Path:
    rng = np.random.default_rng(4)
    path = tmp_path / "measured.csv"
    path.write_text(trials_csv(synthetic_study, synthetic, random_settings(synthetic_study, 12,
                                                                           rng),
                               {"straw_ground": 0.8}, NOISE, 3, rng), encoding="utf-8")
    return path


def _results(tmp_path: Path, study: Study, backend: SyntheticBackend) -> Path:
    d = build_design(study)
    runs = backend.simulate(d.actual, {}, [1])
    lines = ["rotor_speed_rpm,forward_speed_m_s,clearance_cm,R1_chopping_rate_pct,"
             "R2_throwing_cv_pct"]
    lines += [",".join(f"{v:.6g}" for v in (*row, runs["chopping_rate"][i, 0],
                                             runs["throwing_cv"][i, 0]))
              for i, row in enumerate(d.actual)]
    path = tmp_path / "results.csv"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_json_contract_and_report(tmp_path: Path, measured: Path, synthetic_study: Study,
                                  synthetic: SyntheticBackend,
                                  capsys: pytest.CaptureFixture[str]) -> None:
    report = tmp_path / "report.html"
    results = _results(tmp_path, synthetic_study, synthetic)
    rc = main(["discrepancy", STUDY, "--measured", str(measured), "--results", str(results),
               "--seeds", "3", "--holdout", "4", "--out", str(tmp_path / "out"), "--json",
               "--report", str(report)])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc == json.loads((tmp_path / "out" / "discrepancy.json").read_text())
    assert doc["schema"] == "demdoe.discrepancy/1"
    for key in ("detected", "verdict", "effect", "candidates", "calibrated", "gap_before",
                "gap_after", "heldout", "discriminating_experiment"):
        assert key in doc
    for d in doc["detected"].values():
        assert {"p", "magnitude", "trend"} <= set(d)
    assert doc["detected"]["chopping_rate"]["trend"]["steepest"] == "forward_speed"
    assert (doc["verdict"], doc["effect"]) == ("named", "straw_ground")
    for c in doc["candidates"]:
        assert {"name", "score", "delta_bic", "strength", "absorbed_by_existing"} <= set(c)
    assert list(doc["calibrated"]) == ["straw_ground.friction"]
    for g in (doc["gap_before"], doc["gap_after"]):
        assert {"rmse", "points"} <= set(g["chopping_rate"])
        assert len(g["chopping_rate"]["points"]) == len(doc["heldout"]) == 4
    assert doc["gap_after"]["chopping_rate"]["rmse"] < doc["gap_before"]["chopping_rate"]["rmse"]
    # against the study's own (effect-free) results the shortfall shows as well
    assert doc["detected_vs_results"]["chopping_rate"]["p"] < 0.05
    html = report.read_text()
    assert html.count('data-plot="gap"') == 2 and "<svg" in html
    iv = doc["gap_standardised"]["shrink_interval"]
    assert iv["level"] == 0.95 and 0.0 <= iv["low"] <= doc["gap_standardised"]["shrink"]
    assert iv["high"] is None or iv["high"] >= doc["gap_standardised"]["shrink"]
    assert f"95 % interval {fmt_num(iv['low'])} to " in html
    assert "straw_ground" in html and "http" not in html.replace(
        "http-equiv", "").split("<main>")[1]


@pytest.mark.parametrize(("args", "field"), [
    (["--effects", "air_drag,warp_drive"], "--effects"),
    (["--holdout", "11"], "--holdout"),
    (["--fidelity", "bench"], "--fidelity"),
    (["--noise", "chopping_rate"], "--noise"),
])
def test_bad_options_exit_2_naming_the_field(tmp_path: Path, measured: Path,
                                             capsys: pytest.CaptureFixture[str],
                                             args: list[str], field: str) -> None:
    out = tmp_path / "out"
    rc = main(["discrepancy", STUDY, "--measured", str(measured), "--out", str(out), *args])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and f"error: {field}" in err
    assert not out.exists()  # nothing written


def test_calibration_search_is_the_one_the_api_takes(tmp_path: Path, measured: Path,
                                                     synthetic_study: Study,
                                                     synthetic: SyntheticBackend,
                                                     capsys: pytest.CaptureFixture[str]
                                                     ) -> None:
    """``--calibration`` has the REST body's names and default (one definition), and the
    search it names is the one step 3 runs: the same document as the workflow in process
    with that option, and batched (the default) and Brent's search spend different runs."""
    from api.routes.discrepancy import DiscrepancyIn

    with pytest.raises(SystemExit) as exit_:  # argparse's refusal, on one line
        main(["discrepancy", STUDY, "--measured", str(measured), "--out", str(tmp_path / "x"),
              "--calibration", "newton"])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and err.count("\n") == 1
    assert "error: argument --calibration: invalid choice: 'newton'" in err
    assert not (tmp_path / "x").exists()
    body = DiscrepancyIn.model_json_schema()["properties"]["calibration"]
    assert (tuple(body["enum"]), body["default"]) == (SEARCHES, DEFAULT_SEARCH)
    docs = {}
    for search in (None, *SEARCHES):
        extra = [] if search is None else ["--calibration", search]
        rc = main(["discrepancy", STUDY, "--measured", str(measured), "--seeds", "2",
                   "--holdout", "4", "--out", str(tmp_path / str(search)), "--json", *extra])
        assert rc == 0
        docs[search] = json.loads(capsys.readouterr().out)
    assert docs[None] == docs[DEFAULT_SEARCH]
    assert docs["batched"]["effect"] == docs["brent"]["effect"] == "straw_ground"
    strengths = {k: [it["strength"] for it in docs[k]["calibration"][0]["iterations"]]
                 for k in SEARCHES}
    assert strengths["batched"] != strengths["brent"]
    grid = np.diff(strengths["batched"][1:7])  # the start, then 6 strengths evenly at once
    assert grid == pytest.approx(np.full(5, grid[0])) and grid[0] > 0
    inproc = investigate(synthetic_study, read_measured(measured, synthetic_study), synthetic,
                         Options(seeds=2, holdout=4, calibration="brent"))
    assert json.loads(json.dumps(inproc)) == docs["brent"]


@pytest.mark.parametrize(("csv", "field"), [
    ("rotor_speed,forward_speed,clearance,chopping_rate\n2300,1,10,90\n2000,1,10,91\n",
     "measured.rotor_speed"),
    ("rotor_speed,forward_speed,clearance,torque_nm\n2000,1,10,90\n", "measured.torque_nm"),
    ("rotor_speed,forward_speed,clearance,chopping_rate\n2000,1,10,90\n1900,1,10,91\n"
     "1800,1,9,90\n", "--noise chopping_rate"),
    ("rotor_speed,forward_speed,clearance,chopping_rate\n2000,1,10,90\n", "measured"),
])
def test_bad_measured_data_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                  csv: str, field: str) -> None:
    path = tmp_path / "m.csv"
    path.write_text(csv, encoding="utf-8")
    extra = ["--noise", "chopping_rate=0.5"] if field == "measured" else []
    rc = main(["discrepancy", STUDY, "--measured", str(path), "--out", str(tmp_path / "o"),
               *extra])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1
    assert f"error: {field}:" in err


def test_a_backend_without_effects_is_refused(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["discrepancy", str(EXAMPLES / "reference_study.yaml"), "--measured",
               str(EXAMPLES / "reference_field_validation.csv"), "--out", str(tmp_path / "o")])
    assert rc == 2
    assert "error: simulation" in capsys.readouterr().err


def test_without_a_simulator_the_results_still_answer_step_1(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The study's five field trials against its published surface: 91.75 % measured where
    the study's fit predicts 94.19 % (Applied Sciences 16(4) 1934)."""
    rc = main(["discrepancy", str(EXAMPLES / "reference_study.yaml"), "--measured",
               str(EXAMPLES / "reference_field_validation.csv"), "--results",
               str(EXAMPLES / "reference_bbd_results.csv"), "--out", str(tmp_path / "o"),
               "--json"])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["schema"] == "demdoe.discrepancy/1" and doc["baseline"] == "results"
    assert (doc["verdict"], doc["reason"], doc["effect"]) == ("none", "no_simulator", None)
    r1 = doc["detected"]["chopping_rate"]
    assert r1["mean_residual"] == pytest.approx(91.75 - 94.19, abs=0.01)
    assert r1["p"] < 0.01 and r1["trend"] is None  # one setting: no trend
    assert doc["gap_before"]["chopping_rate"]["points"][0]["trials"] == 5
