"""Virtual cutting (double shear) of a 150 mm straw across a blade edge.

The straw lies on two shear plates that grip it (their spheres held fixed, as a fixture's
clamps do) with a gap of two sphere spacings; the blade drives the sphere in the gap down at
constant speed (``fix move linear``, the blade's edge holding the cut section) and the load is
the force the straw puts on it. By symmetry that sphere does not rotate, so the two bonds
across the gap carry shear force and hardly any moment: the test measures the bond's shear
strength, peak = 2 tau_max A_b, as the study calibrated tau_max against its cutting test.

Why not a mesh blade: with the table's straw contact modulus (E 2.8 MPa) a steel edge sinks
into a sphere ~10 mm (more than its radius) before it carries 2 tau_max A_b of the study's
straw; the measured curve would be the Hertz contact's, not the straw's shear. Only bonds
and the kinematic section move, so there is no inertia to make the test dynamic; the bond
damping force (fraction ``damp`` of critical) is reported through kinetic/work as elsewhere.
If the bonds are so soft in shear that they stretch to sigma_max first, the break mode says
so (``failure_mode`` normal) and the peak then measures the tensile strength instead.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from solver.dem.calibration import deckparts as dp
from solver.dem.calibration.curves import detect_stages, initial_stiffness, work_done
from solver.dem.calibration.events import read_breaks
from solver.dem.calibration.loading import Loading, plan_loading
from solver.dem.calibration.plots import plot_curve
from solver.dem.calibration.presets import CalibrationFidelity
from solver.dem.calibration.results import VirtualTestResult, write_csv
from solver.dem.calibration.series import check_no_loss_before_break, read_series, record_fix
from solver.dem.calibration.specimen import Specimen, build_specimen
from solver.dem.materials import DemParameters
from solver.dem.runner import run_liggghts

OVERSHOOT = 1.6
"""Travel beyond the shear displacement at which tau_max is reached (tau_max / kt)."""
MAX_TRAVEL_SPACINGS = 3.0
SERIES_FILE = "shear.txt"
COLUMNS = ("load", "zfree", "ke", "erot", "broken", "atoms")
CATCH_MARGIN_M = 0.02


@dataclass(frozen=True)
class ShearPlan:
    specimen: Specimen
    loading: Loading
    every: int

    def crosshead(self, n: np.ndarray) -> np.ndarray:
        return np.asarray(self.loading.speed * self.loading.time_step * n, dtype=float)


def plan_shear(params: DemParameters, fid: CalibrationFidelity, *,
               time_step: float | None = None) -> ShearPlan:
    specimen = build_specimen(params, fid.sphere_radius_m)
    chain = specimen.chain
    bond = chain.bond
    slip = bond.tangential_strength / bond.tangential_stiffness  # tau = kt * delta
    travel = min(OVERSHOOT * slip, MAX_TRAVEL_SPACINGS * chain.spacing)
    omega = math.sqrt(2.0 * bond.shear_spring / chain.sphere_mass)
    period = 2.0 * math.pi / omega
    loading = plan_loading(chain, params, fid, travel=travel, period=period,
                           time_step=time_step)
    return ShearPlan(specimen=specimen, loading=loading,
                     every=max(1, loading.steps // fid.curve_points))


def write_deck(plan: ShearPlan, workdir: Path) -> Path:
    chain = plan.specimen.chain
    rc, n = chain.contact_radius, chain.sphere_count
    m = CATCH_MARGIN_M
    half = chain.length / 2.0 + 0.02 + m
    box = dp.Box((-half, -0.02 - m, -0.03 - m - plan.loading.travel),
                 (half, 0.02 + m, 0.05 + m + plan.loading.travel))
    centres = np.zeros((n, 3))
    centres[:, 0] = plan.specimen.x_positions()
    dp.write_data(workdir / dp.DATA_FILE, chain, [centres], box)
    free = plan.specimen.centre_index + 1
    lo, hi = box.lo, box.hi
    lines = [
        "# demdoe virtual double-shear cutting test: rendered, do not edit",
        *dp.header(dp.DATA_FILE, plan.loading.time_step, 0.5 * rc, piece_spheres=n),
        *dp.contact(plan.specimen.params, chain),
        *[f"fix catch{i} all wall/gran {dp.wall_model()} primitive type 2 {kind} {dp.g(pos)}"
          for i, (kind, pos) in enumerate((("zplane", lo[2] + m), ("xplane", lo[0] + m),
                                           ("xplane", hi[0] - m), ("yplane", lo[1] + m),
                                           ("yplane", hi[1] - m)))],
        f"group free id {free}",
        "group grip subtract all free",
        "fix grip grip freeze",  # the shear plates' clamps: gripped spheres do not move
        "fix integr grip nve/sphere",
        "thermo_modify lost ignore",
        f"fix blade free move linear 0 0 {dp.g(-plan.loading.speed)}",
        f"variable load equal fz[{free}]",
        f"variable zfree equal z[{free}]",
        "variable natoms equal atoms",
        "compute ke all ke",
        "compute erot all erotate/sphere",
        record_fix("rec", plan.every, SERIES_FILE,
                   ["v_load", "v_zfree", "c_ke", "c_erot", "c_bonds[2]", "v_natoms"]),
        f"thermo {max(1, plan.loading.steps // 20)}",
        f"run {plan.loading.steps}",
    ]
    deck = workdir / "in.shear"
    deck.write_text("\n".join(lines) + "\n", encoding="ascii")
    return deck


def run_shear(params: DemParameters, fid: CalibrationFidelity, workdir: Path, *,
              time_step: float | None = None, timeout_s: float = 600.0,
              cancel: threading.Event | None = None) -> VirtualTestResult:
    plan = plan_shear(params, fid, time_step=time_step)
    workdir.mkdir(parents=True, exist_ok=True)
    deck = write_deck(plan, workdir)
    run_liggghts(deck, workdir, timeout_s=timeout_s, cancel=cancel, allow_lost_atoms=True)
    return analyse(plan, workdir, fid.name)


def analyse(plan: ShearPlan, workdir: Path, fidelity: str) -> VirtualTestResult:
    s = read_series(workdir / SERIES_FILE, COLUMNS)
    chain = plan.specimen.chain
    check_no_loss_before_break(s["atoms"], s["broken"], chain.sphere_count)
    cross = plan.crosshead(s["step"] - (plan.every - 1) / 2.0)
    cross = cross - cross[0]
    load = s["load"]
    disp = s["zfree"][0] - s["zfree"]  # the cut sphere's shear displacement
    bond = chain.bond
    slip = bond.tangential_strength / bond.tangential_stiffness
    window = min(0.25 * slip, 0.25 * chain.spacing)
    k, b = initial_stiffness(cross, load, window)
    stages = detect_stages(cross, load, k, b, window, broken=s["broken"])
    work = work_done(cross, load)
    peak = int(np.argmax(load))
    kinetic = s["ke"] + s["erot"]
    qs = float(kinetic[: peak + 1].max() / work[peak]) if work[peak] > 0 else math.nan
    breaks = read_breaks(workdir / dp.BREAKS_FILE)
    predicted = 2.0 * bond.tangential_strength * bond.area
    figures: dict[str, Any] = {
        "peak_load_n": stages.peak_load,
        "displacement_at_peak_mm": float(cross[peak]) * 1e3,
        "initial_stiffness_n_per_mm": k / 1e3,
        "fractured": stages.fracture,
        "failure_mode": breaks[0].mode if breaks else None,
        "peak_load_shear_theory_n": predicted,
        "kinetic_to_work_ratio": qs,
        "bonds_broken": len(breaks),
        "shear_stiffness_theory_n_per_mm": 2.0 * bond.shear_spring / 1e3,
    }
    notes = []
    if not breaks:
        notes.append(f"no bond broke within {plan.loading.travel * 1e3:.3g} mm: the bonds' "
                     f"shear slip to tau_max is {slip * 1e3:.3g} mm")
    elif breaks[0].mode != "shear":
        notes.append(f"the first bond broke in {breaks[0].mode} mode: this peak measures "
                     "sigma_max (bond stretch), not tau_max")
    if not qs < 0.05:
        notes.append(f"kinetic energy reached {qs:.2g} of the work: not quasi-static")
    rows = [[float(cross[i]) * 1e3, float(disp[i]) * 1e3, float(load[i]), float(work[i]),
             float(kinetic[i]), float(s["broken"][i])] for i in range(len(load))]
    csv_path = write_csv(workdir / "shear_curve.csv", ["blade_mm", "straw_mm", "load_n",
                                                       "work_j", "kinetic_j", "bonds_broken"],
                         rows)
    plot = plot_curve(workdir / "shear_curve.svg", [r[0] for r in rows], [r[2] for r in rows],
                      title="virtual cutting (double shear)", xlabel="blade travel (mm)",
                      ylabel="load (N)", marks=[(float(cross[peak]) * 1e3, "peak")],
                      line=(k / 1e3, b))
    return VirtualTestResult(
        test="shear", fidelity=fidelity, figures=figures, curve=[[r[0], r[2]] for r in rows],
        details={"stages": stages.as_dict(), "loading": plan.loading.as_dict(),
                 "breaks": [e.as_dict() for e in breaks[:20]]},
        notes=notes, files={"curve_csv": csv_path.name, "plot": plot.name, "deck": "in.shear",
                            "log": "log.liggghts"})
