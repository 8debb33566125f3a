"""Calibration hits user targets with few runs; the CLI and bad input behave."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import pytest

from solver.cli import straw_commands
from solver.dem.calibration import calibrate, fidelity_preset, load_targets, write_parameters
from solver.dem.calibration.bending import plan_bending
from solver.dem.calibration.shear import run_shear
from solver.dem.calibration.strength import strength_plan
from solver.dem.calibration.targets import Targets
from solver.dem.materials import DemParameters, load_parameters, parameters_from_mapping
from solver.dem.straw import study_target
from solver.errors import DemdoeError, InputError

SMOKE = fidelity_preset("smoke")
STIFF = {"bond_normal_stiffness_per_area": 8.6e10, "bond_tangential_stiffness_per_area": 7.7e10}


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="demdoe")
    straw_commands.register(parser.add_subparsers(dest="command", required=True))
    return parser


def _main(argv: list[str]) -> int:
    """What solver/cli/main.py does with a handler: typed errors -> one line, exit 2."""
    args = _parser().parse_args(argv)
    try:
        return int(args.handler(args))
    except DemdoeError as err:
        print(f"error: {err.one_line()}")
        return 2


@pytest.mark.liggghts
def test_calibration_hits_target_ei_and_writes_a_params_file(tmp_path: Path) -> None:
    base = DemParameters()
    ei_base = plan_bending(base, SMOKE).specimen.chain.properties().bending_stiffness
    goal = 3.0 * ei_base
    result = calibrate(base, Targets(bending_ei_n_m2=goal), SMOKE, tmp_path / "runs")
    assert result.converged == {"bending_ei_n_m2": True}
    last = result.iterations[-1]
    assert abs(last.measured / goal - 1) <= 0.03
    assert len(result.iterations) <= 3  # proportional update, not a search
    out = write_parameters(tmp_path / "cal.yaml", result, "smoke")
    again = load_parameters(out)  # what --params accepts
    assert again.bond_normal_stiffness_per_area == pytest.approx(
        result.params.bond_normal_stiffness_per_area)
    ratio = again.bond_tangential_stiffness_per_area / again.bond_normal_stiffness_per_area
    assert ratio == pytest.approx(base.bond_tangential_stiffness_per_area
                                  / base.bond_normal_stiffness_per_area)


@pytest.mark.liggghts
@pytest.mark.parametrize(("kink", "fitted"), [(0.0, "bond_normal_strength"),
                                              (1.0, "straw_kink_factor")])
def test_calibration_hits_target_shear_and_bending_peaks(tmp_path: Path, kink: float,
                                                         fitted: str) -> None:
    # An unkinked straw peaks at fracture (sigma_max is fitted); a kinking one at its kink
    # (the kink factor is fitted, sigma_max left alone)
    base = parameters_from_mapping({**STIFF, "straw_kink_factor": kink})
    targets = Targets(shear_peak_load_n=150.0, bending_peak_load_n=8.0)
    result = calibrate(base, targets, SMOKE, tmp_path)
    assert result.converged == {"bending_peak_load_n": True, "shear_peak_load_n": True}
    finals = {i.target: i for i in result.iterations}
    assert finals["shear_peak_load_n"].measured == pytest.approx(150.0, rel=0.03)
    assert finals["bending_peak_load_n"].measured == pytest.approx(8.0, rel=0.03)
    assert result.params.bond_tangential_strength < base.bond_tangential_strength
    assert finals["bending_peak_load_n"].parameter == fitted
    assert getattr(result.params, fitted) != getattr(base, fitted)
    other = ({"bond_normal_strength", "straw_kink_factor"} - {fitted}).pop()
    assert getattr(result.params, other) == getattr(base, other)
    assert len(result.iterations) <= 8


def _limits(params: DemParameters, **change: float) -> tuple[float, float]:
    target = study_target(parameters_from_mapping({**params.model_dump(), **change}))
    return target.failure_moment, target.shear_failure_force


@pytest.mark.parametrize(("values", "bending", "shear"), [
    ({}, "bond_contact_range_factor", None),  # default straw: one knob for both
    (STIFF, "bond_normal_strength", "bond_tangential_strength"),  # the stresses govern
])
def test_strength_plan_fits_the_parameter_that_moves_the_break_load(
        values: dict[str, float], bending: str, shear: str | None) -> None:
    params = parameters_from_mapping(values)
    plan = strength_plan(params, bending=True, shear=True)
    assert (plan.bending, plan.shear) == (bending, shear)
    moment, force = _limits(params)
    # the knob fitted to the bending peak moves the failure moment proportionally ...
    assert _limits(params, **{bending: getattr(params, bending) * 0.8})[0] == pytest.approx(
        0.8 * moment)
    for inert in {"bond_normal_strength", "bond_contact_range_factor"} - {bending}:
        # ... and the one not fitted does not move it (not by -20 %, at least)
        assert _limits(params, **{inert: getattr(params, inert) * 0.8})[0] > 0.85 * moment
    if shear is None:
        # the one factor moves the shear limit too: say it, do not pretend to fit it
        assert _limits(params, **{bending: getattr(params, bending) * 0.8})[1] == (
            pytest.approx(0.8 * force))
        assert any("shear_peak_load_n" in n and "not fitted" in n for n in plan.notes)
    else:
        assert _limits(params, **{shear: getattr(params, shear) * 0.8})[1] == pytest.approx(
            0.8 * force)
        assert plan.notes == ()
    alone = strength_plan(params, bending=False, shear=True)
    assert alone.shear == (shear or "bond_contact_range_factor") and alone.bending is None


@pytest.mark.liggghts
def test_calibration_fits_the_default_straws_shear_by_its_contact_range(
        tmp_path: Path) -> None:
    # the default straw's bonds are lost at the end of their contact, far below tau_max:
    # fitting tau_max would move nothing; the contact range factor moves the peak
    base = DemParameters()
    before = float(run_shear(base, SMOKE, tmp_path / "before").figures["peak_load_n"])
    goal = 0.7 * before
    result = calibrate(base, Targets(shear_peak_load_n=goal), SMOKE, tmp_path / "runs")
    assert result.converged == {"shear_peak_load_n": True}
    assert result.fitted == {"shear_peak_load_n": "bond_contact_range_factor"}
    assert result.iterations[-1].measured == pytest.approx(goal, rel=0.03)
    assert result.params.bond_contact_range_factor < 1.0
    assert result.params.bond_tangential_strength == base.bond_tangential_strength
    assert any("bond_tangential_strength is inert" in n for n in result.notes)
    assert len(result.iterations) <= 3


@pytest.mark.liggghts
def test_calibration_with_both_peaks_fits_one_and_reports_the_other(tmp_path: Path) -> None:
    # a contact-limited straw that breaks on the rollers (the contact range at 0.4, M_f l/EI
    # 1.6): the factor sets both peaks, so only the bending one is fitted; the shear is
    # measured at the result and its residual reported, not claimed
    base = parameters_from_mapping({"bond_contact_range_factor": 0.4})
    targets = Targets(bending_peak_load_n=0.09, shear_peak_load_n=10.0)
    result = calibrate(base, targets, SMOKE, tmp_path / "runs")
    assert result.fitted == {"bending_peak_load_n": "bond_contact_range_factor",
                             "shear_peak_load_n": None}
    assert result.converged == {"bending_peak_load_n": True, "shear_peak_load_n": False}
    bending = [i for i in result.iterations if i.target == "bending_peak_load_n"]
    assert bending[-1].measured == pytest.approx(0.09, rel=0.03)
    assert 0.0 < result.params.bond_contact_range_factor < 0.4
    for inert in ("bond_normal_strength", "bond_tangential_strength"):
        assert getattr(result.params, inert) == getattr(base, inert)
    (shear,) = [i for i in result.iterations if i.target == "shear_peak_load_n"]
    again = run_shear(result.params, SMOKE, tmp_path / "again").figures["peak_load_n"]
    assert shear.measured == pytest.approx(again, rel=1e-9)  # measured at the result
    assert shear.as_dict()["residual"] == pytest.approx(again - 10.0)
    assert any("not fitted" in n for n in result.notes)
    cal = write_parameters(tmp_path / "cal.yaml", result, "smoke").read_text()
    assert "# note:" in cal and "not fitted" in cal


@pytest.mark.liggghts
def test_cli_calibrate_says_which_target_it_did_not_fit(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    params, targets = tmp_path / "p.json", tmp_path / "t.yaml"
    params.write_text(json.dumps({"bond_contact_range_factor": 0.4}))
    targets.write_text("bending_peak_load_n: 0.09\nshear_peak_load_n: 10.0\n")
    out = tmp_path / "cal.yaml"
    code = _main(["calibrate", "--targets", str(targets), "--params", str(params),
                  "--out", str(out), "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 1  # the shear target is not met, and the exit says so
    assert doc["fitted"] == {"bending_peak_load_n": "bond_contact_range_factor",
                             "shear_peak_load_n": None}
    assert doc["converged"] == {"bending_peak_load_n": True, "shear_peak_load_n": False}
    assert any("not fitted" in n for n in doc["notes"])
    fitted = load_parameters(out)
    assert fitted.bond_contact_range_factor == pytest.approx(
        doc["parameters"]["bond_contact_range_factor"])
    assert fitted.bond_normal_strength == DemParameters().bond_normal_strength


@pytest.mark.liggghts
def test_cli_straw_test_json_has_the_figures(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    params = tmp_path / "p.json"
    params.write_text(json.dumps(STIFF))
    code = _main(["straw-test", "shear", "--params", str(params), "--json",
                  "--out", str(tmp_path / "run")])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    for key in ("peak_load_n", "displacement_at_peak_mm", "initial_stiffness_n_per_mm",
                "curve"):
        assert key in doc
    assert all(len(p) == 2 for p in doc["curve"])
    assert (tmp_path / "run" / "shear_curve.csv").is_file()


@pytest.mark.liggghts
def test_cli_bending_json_has_ei(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    params = tmp_path / "p.yaml"
    params.write_text("bond_normal_stiffness_per_area: 3.0e10\n"
                      "bond_tangential_stiffness_per_area: 2.7e10\n")
    assert _main(["straw-test", "bending", "--params", str(params), "--json",
                  "--out", str(tmp_path / "b")]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["ei_simulated_n_m2"] == pytest.approx(doc["ei_beam_theory_n_m2"], rel=0.1)
    assert doc["supports"] == "rollers"


def test_cli_refuses_unknown_supports(tmp_path: Path) -> None:
    with pytest.raises(SystemExit) as err:
        _main(["straw-test", "bending", "--supports", "clamped", "--out", str(tmp_path / "x")])
    assert err.value.code == 2


@pytest.mark.parametrize(("values", "field"), [
    ({"straw_inner_diameter": 7.0}, "straw_inner_diameter"),
    ({"sphere_geometric_radius": 0.7, "sphere_contact_radius": 0.8}, "sphere_geometric_radius"),
    ({"straw_shear_modulus": -1.0}, "straw_shear_modulus"),
    ({"bond_normal_strength": -5.0}, "bond_normal_strength"),
    ({"jkr_surface_energy_straw_straw": -0.1}, "jkr_surface_energy_straw_straw"),
])
def test_bad_params_name_the_field(tmp_path: Path, values: dict[str, float], field: str,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(values))
    with pytest.raises(InputError) as err:
        from solver.dem.calibration.bending import plan_bending as plan
        plan(load_parameters(path), SMOKE)
    assert err.value.field == field
    assert _main(["straw-test", "bending", "--params", str(path),
                  "--out", str(tmp_path / "x")]) == 2
    assert field in capsys.readouterr().out


def test_time_step_above_critical_is_refused(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(InputError) as err:
        plan_bending(DemParameters(), SMOKE, time_step=1e-3)
    assert err.value.field == "time_step"
    assert _main(["straw-test", "shear", "--time-step", "1e-3", "--out",
                  str(tmp_path / "x")]) == 2
    assert "time_step" in capsys.readouterr().out
    assert not (tmp_path / "x").exists()  # refused before anything was written


def test_bad_targets_name_the_field(tmp_path: Path) -> None:
    path = tmp_path / "t.yaml"
    path.write_text("bending_peak_load_n: -3\n")
    with pytest.raises(InputError) as err:
        load_targets(path)
    assert err.value.field == "bending_peak_load_n"
    path.write_text("repose_angel_deg: 30\n")
    with pytest.raises(InputError) as err:
        load_targets(path)
    assert err.value.field == "repose_angel_deg"


def test_liggghts_failure_is_reported_with_its_log_tail(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    # a binary that writes a LIGGGHTS-style error and exits 1: the run must be reported
    # failed with that text, exit 2, and the run directory (deck, data) kept
    fake = tmp_path / "lmp"
    fake.write_text("#!/bin/sh\necho 'ERROR: Illegal fix command (demo)' > log.liggghts\n"
                    "exit 1\n")
    fake.chmod(0o755)
    monkeypatch.setitem(os.environ, "DEMDOE_LIGGGHTS", str(fake))
    code = _main(["straw-test", "shear", "--json", "--out", str(tmp_path / "run")])
    assert code == 2
    out = capsys.readouterr()
    doc = json.loads(out.out.split("error:")[0])
    assert doc["status"] == "failed" and "Illegal fix command" in doc["log_tail"]
    assert (tmp_path / "run" / "in.shear").is_file()
