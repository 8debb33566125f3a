"""Angle of repose of a heap of straw pieces: adhesion steepens it; calibrate fits gamma."""

from __future__ import annotations

from pathlib import Path

import pytest

from solver.dem.calibration import calibrate, fidelity_preset, write_parameters
from solver.dem.calibration.repose import run_repose
from solver.dem.calibration.targets import Targets
from solver.dem.materials import DemParameters, load_parameters

pytestmark = pytest.mark.liggghts


def test_repose_angle_grows_with_surface_energy(tmp_path: Path) -> None:
    fid = fidelity_preset("smoke")
    dry = run_repose(DemParameters(), fid, tmp_path / "dry", surface_energy=0.0)
    wet = run_repose(DemParameters(), fid, tmp_path / "wet", surface_energy=0.55)
    assert wet.figures["cohesion_energy_density_j_m3"] > 0.0
    assert dry.figures["cohesion_energy_density_j_m3"] == 0.0
    assert 10.0 < dry.figures["angle_deg"] < 80.0
    assert wet.figures["angle_deg"] > dry.figures["angle_deg"] + 5.0
    assert dry.figures["spheres"] == 3 * dry.figures["pieces"]  # nothing lost
    assert (tmp_path / "wet" / wet.files["profile_csv"]).is_file()


def test_calibration_fits_surface_energy_to_a_target_angle(tmp_path: Path) -> None:
    # A user's target angle of 60 deg at smoke fidelity: dry pieces stand at ~43 deg, the
    # study's gamma 0.55 makes a cliff (~77 deg), so the fit must find a gamma in between,
    # and the parameter file it writes must reproduce the angle within the tolerance.
    fid = fidelity_preset("smoke")
    targets = Targets(repose_angle_deg=60.0, angle_tolerance_deg=2.0, max_runs_per_target=6)
    base = DemParameters()
    result = calibrate(base, targets, fid, tmp_path / "runs")
    assert result.converged == {"repose_angle_deg": True}
    runs = result.iterations
    assert runs[0].value == 0.0 and runs[0].measured < 60.0 - 2.0  # not met without adhesion
    assert len(runs) <= 6
    gamma = result.params.jkr_surface_energy_straw_straw
    assert 0.0 < gamma < base.jkr_surface_energy_straw_straw
    path = write_parameters(tmp_path / "cal.yaml", result, "smoke")
    fitted = load_parameters(path)
    assert fitted.jkr_surface_energy_straw_straw == pytest.approx(gamma)
    again = run_repose(fitted, fid, tmp_path / "check")
    assert again.figures["surface_energy_j_m2"] == pytest.approx(gamma)
    assert abs(again.figures["angle_deg"] - 60.0) <= 2.0
