"""Virtual three-point bending against beam theory, with real LIGGGHTS at smoke fidelity."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from solver.dem.calibration import fidelity_preset
from solver.dem.calibration.bending import plan_bending, run_bending
from solver.dem.materials import DemParameters, parameters_from_mapping

pytestmark = pytest.mark.liggghts

SMOKE = fidelity_preset("smoke")
# A straw 60x stiffer in bending than the study's ring tube and a little weaker, without a
# kink (elastic up to its strength): it breaks at ~13 mm deflection of the 60 mm span, where
# large deflection bends the curve.
BREAKING = {"bond_normal_stiffness_per_area": 3.0e10,
            "bond_tangential_stiffness_per_area": 2.7e10,
            "bond_normal_strength": 4.4e6, "straw_kink_factor": 0.0}
ELASTIC = DemParameters()  # the study's straw: no kink
KINKED = parameters_from_mapping({"straw_kink_factor": 1.0})  # the same straw, kinking at
# Brazier's moment


def test_small_deflection_stiffness_matches_beam_theory(tmp_path: Path) -> None:
    params = DemParameters()
    result = run_bending(params, SMOKE, tmp_path, max_deflection=1.8e-3)
    f = result.figures
    # k = 48 EI / l^3 for the chain's own EI (kn I_b L), independent of how it was fitted
    chain = plan_bending(params, SMOKE).specimen.chain
    ei = chain.bond.normal_stiffness * chain.bond.second_moment * chain.spacing
    assert f["ei_beam_theory_n_m2"] == pytest.approx(ei, rel=1e-9)
    assert f["ei_simulated_n_m2"] == pytest.approx(ei, rel=0.10)
    assert f["initial_stiffness_n_per_mm"] == pytest.approx(48 * ei / 0.06**3 / 1e3, rel=0.10)
    assert f["kinetic_to_work_ratio"] < 0.05  # quasi-static at the smoke rate
    assert f["bonds_broken"] == 0


def test_bending_curve_shows_linear_nonlinear_and_fracture(tmp_path: Path) -> None:
    result = run_bending(parameters_from_mapping(BREAKING), SMOKE, tmp_path)
    f, stages = result.figures, result.details["stages"]
    assert f["fractured"] and f["three_stages"], stages
    assert 0 < stages["linear"]["to_mm"] < stages["nonlinear"]["to_mm"]
    assert stages["fracture"]["load_drop_fraction"] > 0.5
    assert f["bonds_broken"] >= 1
    # the fracture load is the failure moment's, 4 M_f / l, within large-deflection effects
    assert f["peak_load_n"] == pytest.approx(f["peak_load_beam_theory_n"], rel=0.25)
    assert f["ei_simulated_n_m2"] == pytest.approx(f["ei_beam_theory_n_m2"], rel=0.10)
    peak = max(load for _, load in result.curve)
    assert peak == pytest.approx(f["peak_load_n"])
    with (tmp_path / result.files["curve_csv"]).open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(result.curve) and "crosshead_mm" in rows[0]
    assert (tmp_path / result.files["plot"]).read_text().lstrip().startswith("<?xml")


def test_kinking_straw_on_rollers_kinks_at_mid_span_and_tears(tmp_path: Path) -> None:
    # The kinking straw (Brazier) kinks at M_k = 1.23 EI / l, well within what a simply
    # supported elastica carries: linear bending up to the kink (4 M_k / l at the
    # small-deflection deflection 4 M_k / (l k)), a plateau while the hinge turns (the
    # nonlinear stage), then the hinge tears at mid-span and the load drops to nothing.
    params = KINKED
    result = run_bending(params, SMOKE, tmp_path)
    f, stages = result.figures, result.details["stages"]
    assert f["supports"] == "rollers" and f["kinked"]
    assert f["peak_moment_to_elastica_limit"] < 1.0
    assert f["fractured"] and f["three_stages"], stages
    kink_load = f["peak_load_beam_theory_n"]
    assert kink_load == pytest.approx(4 * f["kink_moment_n_m"] / 0.06)
    kink_mm = kink_load / (48 * f["ei_beam_theory_n_m2"] / 0.06**3) * 1e3
    assert 0.8 * kink_mm < stages["nonlinear"]["from_mm"] < 1.2 * kink_mm
    assert f["peak_load_n"] == pytest.approx(kink_load, rel=0.25)
    assert stages["fracture"]["load_drop_fraction"] > 0.9
    first = result.details["breaks"][0]
    spacing = plan_bending(params, SMOKE).specimen.chain.spacing
    assert first["mode"] == "kink" and abs(first["x_mm"]) <= 1.5 * spacing * 1e3
    assert f["kinetic_to_work_ratio"] < 0.05
    assert f["ei_simulated_n_m2"] == pytest.approx(f["ei_beam_theory_n_m2"], rel=0.10)


def test_softening_kink_loses_load_before_its_hinge_tears(tmp_path: Path) -> None:
    # A straw that folds 0.3 rad past its kink before the wall tears, carrying half its kink
    # moment by then: after the kink the load falls while the mid-span hinge turns, where
    # the plateau (above) holds it.
    residual = 0.5
    params = parameters_from_mapping({"straw_kink_factor": 1.0, "straw_kink_residual": residual,
                                      "straw_kink_tear_rotation": 0.3})
    result = run_bending(params, SMOKE, tmp_path, max_deflection=20e-3)
    f = result.figures
    assert f["supports"] == "rollers" and f["kinked"] and f["fractured"]
    assert f["peak_load_n"] == pytest.approx(f["peak_load_beam_theory_n"], rel=0.25)
    first = result.details["breaks"][0]
    assert first["mode"] == "kink"
    with (tmp_path / result.files["curve_csv"]).open() as fh:
        rows = list(csv.DictReader(fh))
    intact = [float(r["load_n"]) / f["peak_load_n"] for r in rows
              if float(r["bonds_broken"]) == 0]
    after_peak = intact[int(np.argmax(intact)):]
    # a softening branch, not one step's drop: the load passes down through the band
    # between the kink load and the residual's, and the wall tears on its way down
    assert sum(residual + 0.05 < q < 0.95 for q in after_peak) >= 3, after_peak
    assert 0.5 * residual < after_peak[-1] < (1.0 + residual) / 2
    assert f["kinetic_to_work_ratio"] < 0.05


def test_study_straw_on_rollers_slides_through_without_breaking(tmp_path: Path) -> None:
    # The study's straw (no kink): its failure moment is above what a simply
    # supported elastica can carry on a 60 mm span, so it must slide in over the grooved
    # rollers, lose load and break nothing; the groove keeps it on the rig (no sphere leaves
    # the box, which analyse() would report as an error).
    result = run_bending(ELASTIC, SMOKE, tmp_path)
    f = result.figures
    assert f["supports"] == "rollers" and not f["kinked"]
    assert f["peak_moment_to_elastica_limit"] > 1.0
    assert not f["fractured"] and f["bonds_broken"] == 0
    assert f["slid_through"] and result.details["stages"]["fracture"] is None
    # the load peaks below the small-deflection fracture load 4 M_f / l it never reaches
    assert f["peak_load_n"] < f["peak_load_beam_theory_n"]
    assert any("cannot break on simple supports" in n for n in result.notes)
    assert f["kinetic_to_work_ratio"] < 0.05


def test_study_straw_pinned_shows_three_stages_and_breaks_at_mid_span(tmp_path: Path) -> None:
    # Pinned at the supports (no sliding in), the study's straw bends linearly, stiffens as
    # it stretches (membrane tension) and breaks at mid-span with the load dropping to ~0.
    params = ELASTIC
    result = run_bending(params, SMOKE, tmp_path, supports="pinned")
    f, stages = result.figures, result.details["stages"]
    assert f["fractured"] and f["three_stages"], stages
    assert 0 < stages["linear"]["to_mm"] < stages["nonlinear"]["to_mm"]
    assert stages["fracture"]["load_drop_fraction"] > 0.9
    assert f["kinetic_to_work_ratio"] < 0.05  # quasi-static up to the peak
    first = result.details["breaks"][0]
    spacing = plan_bending(params, SMOKE).specimen.chain.spacing
    assert first["mode"] == "normal" and abs(first["x_mm"]) <= spacing * 1e3  # mid-span
    assert first["sigma_pa"] == pytest.approx(
        result.details["specimen"]["sigma_max_pa"], rel=0.01)
    # bending alone would break it at 4 M_f / l; the straw's tension adds to that, and at
    # ~11 mm deflection (chord slope ~0.35) it carries about two thirds of the load
    assert f["peak_load_beam_theory_n"] < f["peak_load_n"] < 6.0 * f["peak_load_beam_theory_n"]
    k_theory = 48.0 * f["ei_beam_theory_n_m2"] / 0.06**3  # N/m
    beam_fracture_mm = f["peak_load_beam_theory_n"] / k_theory * 1e3  # 19.8 mm
    assert 5.0 < f["displacement_at_peak_mm"] < beam_fracture_mm  # tension breaks it sooner
    assert f["ei_simulated_n_m2"] == pytest.approx(f["ei_beam_theory_n_m2"], rel=0.10)
