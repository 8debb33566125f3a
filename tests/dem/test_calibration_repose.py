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
    for result in (dry, wet):
        f = result.figures
        assert f["heaps"] == fid.repose_heaps == len(f["heap_angles_deg"])
        assert f["angle_deg"] == pytest.approx(sum(f["heap_angles_deg"]) / f["heaps"])
        assert 0.0 < f["angle_se_deg"] < 15.0
        assert f["spheres"] == 3 * f["pieces"] == 3 * fid.heap_pieces * f["heaps"]  # none lost
    # dry pieces slump into a low heap (the first, square lattice stood at ~43 deg); the
    # study's gamma holds them up, beyond the heaps' scatter
    assert 5.0 < dry.figures["angle_deg"] < 40.0
    spread = 3.0 * (dry.figures["angle_se_deg"] + wet.figures["angle_se_deg"])
    assert wet.figures["angle_deg"] > dry.figures["angle_deg"] + max(spread, 10.0)
    assert (tmp_path / "wet" / wet.files["profile_csv"]).is_file()


def test_calibration_fits_surface_energy_to_a_target_angle(tmp_path: Path) -> None:
    # A user's target angle of 45 deg at smoke fidelity: dry pieces slump to ~14 deg, the
    # study's gamma 0.55 makes cliffs (~79 deg), so the fit must search in between and keep
    # its best run. The angle is the mean of 8 heaps, +-5 deg where it rises (0.05-0.15
    # J/m^2), so whether 4 runs land within 3 deg depends on the build's rounding (the heaps
    # are chaotic); what must hold on real runs is the fit: it brackets the target, closes
    # in on it, reports converged exactly when its best run is within the tolerance, and
    # writes a parameter file that reproduces that run (docs/calibration.md).
    fid = fidelity_preset("smoke")
    goal, tol = 45.0, 3.0
    targets = Targets(repose_angle_deg=goal, angle_tolerance_deg=tol, max_runs_per_target=4)
    base = DemParameters()
    result = calibrate(base, targets, fid, tmp_path / "runs")
    runs = result.iterations
    assert 2 < len(runs) <= 4
    assert runs[0].value == 0.0 and runs[0].measured < goal - tol  # not met without adhesion
    assert runs[1].value == base.jkr_surface_energy_straw_straw
    assert runs[1].measured > goal + tol  # the study's gamma brackets it from above
    best = min(runs, key=lambda it: abs(it.measured - goal))
    assert abs(best.measured - goal) < min(abs(runs[0].measured - goal),
                                           abs(runs[1].measured - goal))
    assert result.converged == {"repose_angle_deg": abs(best.measured - goal) <= tol}
    gamma = result.params.jkr_surface_energy_straw_straw
    assert gamma == best.value
    assert 0.0 < gamma < base.jkr_surface_energy_straw_straw
    path = write_parameters(tmp_path / "cal.yaml", result, "smoke")
    fitted = load_parameters(path)
    assert fitted.jkr_surface_energy_straw_straw == pytest.approx(gamma)
    again = run_repose(fitted, fid, tmp_path / "check")
    assert again.figures["surface_energy_j_m2"] == pytest.approx(gamma)
    assert again.figures["angle_deg"] == pytest.approx(best.measured, rel=1e-9)
