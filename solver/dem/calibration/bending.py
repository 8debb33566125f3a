"""Virtual three-point bending of a 150 mm straw on supports 60 mm apart (the study's test).

Fixture: two steel cylinders under the straw at x = +-30 mm, one above it at mid-span,
moving down at constant speed (``fix move/mesh linear``); the load is the force the straw
exerts on the indenter (``fix mesh/surface/stress``), averaged over each output window.

Displacement is the straw's mid-span deflection relative to its supports (the sphere under
the indenter against the mean of the two on the supports), which is what beam theory
predicts and what an LVDT under the specimen reads. The crosshead travel also contains
the Hertz indentation of the soft straw (E 2.8 MPa) at the three contacts, a nonlinear
compliance that would make the initial slope depend on the contact model; it is recorded
too (CSV column, ``crosshead_*`` figures). EI follows from the initial stiffness as
k = 48 EI / l^3 (simply supported, central load; the overhangs carry no moment).

Supports (``supports=``):

* ``"rollers"`` (default, the study's simply supported test): frictionless steel rollers
  with a shallow V-groove round them that the straw lies in. Without the groove a straw on
  plain rollers yaws about the indenter at ~16 mm deflection (the span grows, the bending
  energy falls) and rolls off the roller ends; the groove's flanks hold it at y = 0, as the
  notched supports of stem-bending rigs do. A straw still slides in over rollers as it bends:
  a simply supported elastic beam cannot take a mid-span moment above ``ELASTICA_MAX_MOMENT``
  EI / l however far it is pushed (its load peaks at 6.67 EI / l^2 and falls), so a straw
  whose peak moment (its kink's, or without a kink its failure moment) is above that slides
  through without breaking (noted in the result). A straw that kinks (``Kink``;
  ``straw_kink_factor`` 1: at 1.23 EI / l, 0.43 of that limit) bends, yields at the kink
  (the nonlinear stage) and tears there (the load drop).
* ``"pinned"``: the same grooved supports, and the straw pinned to them at the two support
  points (free to rotate, not to slide in: a pin through the straw at each support, an
  axially restrained three-point bend). The straw then stretches as it bends (membrane
  tension, a stiffening nonlinear stage) and breaks however flexible it is.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from solver.dem.calibration import deckparts as dp
from solver.dem.calibration import meshes
from solver.dem.calibration.curves import detect_stages, initial_stiffness, work_done
from solver.dem.calibration.events import read_breaks
from solver.dem.calibration.loading import Loading, plan_loading
from solver.dem.calibration.plots import plot_curve
from solver.dem.calibration.presets import CalibrationFidelity
from solver.dem.calibration.results import VirtualTestResult, write_csv
from solver.dem.calibration.series import check_no_loss_before_break, read_series, record_fix
from solver.dem.calibration.specimen import BENDING_SPAN_M, Specimen, build_specimen
from solver.dem.materials import DemParameters
from solver.dem.runner import run_liggghts
from solver.errors import InputError

SUPPORT_RADIUS_M = 5.0e-3
"""Radius of the supports at the bottom of their groove (a testing machine's 5 mm rollers)."""
INDENTER_RADIUS_M = 5.0e-3
GROOVE_FLANK_DEG = 30.0
"""Flank angle of the supports' V-groove to their axis: a shallow V (120 deg included)."""
GROOVE_HALF_WIDTH_CONTACT_RADII = 1.0
"""Groove half-width in chain contact radii: the straw touches each flank half-way up."""
FIXTURE_WIDTH_M = 0.03
SUPPORTS = ("rollers", "pinned")
ELASTICA_MAX_MOMENT = 2.859
"""Largest mid-span moment, in EI / span, of an inextensible elastica simply supported on
frictionless point supports under a central load (reached at 65 deg slope at the supports,
deflection 0.47 span; the load itself peaks earlier, at 6.67 EI / span^2, 0.24 span)."""
MAX_TRAVEL_SPAN_FRACTION = 0.4
"""Deeper than 0.4 span the straw slides off the supports; a test ends there unbroken."""
LINEAR_WINDOW_SPAN_FRACTION = 1.0 / 100.0
"""Small-deflection window for the initial stiffness: deflection <= span / 100."""
RAMP_PERIODS = 3.0
"""The indenter speeds up smoothly over this many first-mode periods: starting at full speed
would ring the straw with an amplitude v / omega, a quarter of the small-deflection window at
the smoke rate."""
SETTLE_PERIODS = 5.0
OVERSHOOT = 1.6
"""Travel beyond the fracture deflection beam theory predicts (large deflection moves it)."""
CATCH_MARGIN_M = 0.02
SERIES_FILE = "bending.txt"
COLUMNS = ("load", "zmid", "zs1", "zs2", "ke", "erot", "broken", "kinked", "atoms")


@dataclass(frozen=True)
class BendingPlan:
    specimen: Specimen
    loading: Loading
    span: float
    settle_steps: int
    ramp_steps: int  # the indenter's speed rises linearly from 0 to full over these
    every: int  # steps per recorded window
    settle_damping: float  # fix viscous gamma while settling, kg/s
    supports: str = "rollers"  # "rollers" (simply supported) or "pinned" (see the module)

    def crosshead(self, steps_since_start: np.ndarray) -> np.ndarray:
        """Indenter travel, m, after ``steps_since_start`` loading steps (ramp, then constant)."""
        n = np.asarray(steps_since_start, dtype=float)
        v, dt, nr = self.loading.speed, self.loading.time_step, float(self.ramp_steps)
        ramp = v * dt * n**2 / (2.0 * nr)
        steady = v * dt * (n - nr / 2.0)
        return np.where(n < nr, ramp, steady)


def first_mode_period(specimen: Specimen, span: float) -> float:
    """Period of the slowest mode the load excites: the overhang as a cantilever
    (omega = 3.516 / a^2 sqrt(EI / mu)); the 60 mm span itself is 1.6x faster."""
    chain = specimen.chain
    props = chain.properties()
    mu = chain.mass / chain.length
    overhang = max((chain.length - span) / 2.0, span / 2.0)
    omega = 3.516 / overhang**2 * math.sqrt(props.bending_stiffness / mu)
    return 2.0 * math.pi / omega


def plan_bending(params: DemParameters, fid: CalibrationFidelity, *, time_step: float | None = None,
                 max_deflection: float | None = None, span: float = BENDING_SPAN_M,
                 supports: str = "rollers") -> BendingPlan:
    """Everything the deck needs; InputError for a bad straw, step or support before any
    file."""
    if supports not in SUPPORTS:
        raise InputError(f"no support kind {supports!r}", field="supports",
                         hint=f"one of {', '.join(SUPPORTS)}")
    specimen = build_specimen(params, fid.sphere_radius_m, span=span)
    props = specimen.chain.properties()
    k_theory = 48.0 * props.bending_stiffness / span**3
    # beam-theory deflection at fracture: to the peak moment, plus the kinked hinge's
    # rotation (each half-span turns by half of it about its support: 4 dz / l = rotation)
    fracture = 4.0 * props.peak_moment / span / k_theory
    if props.governing_kink is not None:
        fracture += props.governing_kink.rotation * span / 4.0
    limit = MAX_TRAVEL_SPAN_FRACTION * span
    travel = min(limit, OVERSHOOT * fracture) if max_deflection is None else min(
        limit, max_deflection)
    travel = max(travel, 3.0 * LINEAR_WINDOW_SPAN_FRACTION * span)
    period = first_mode_period(specimen, span)
    loading = plan_loading(specimen.chain, params, fid, travel=travel, period=period,
                           time_step=time_step)
    dt = loading.time_step
    ramp = math.ceil(RAMP_PERIODS * period / dt)
    loading = replace(loading, steps=loading.steps + ramp // 2)  # the ramp loses half of it
    every = max(1, loading.steps // fid.curve_points)
    settle = every * math.ceil(SETTLE_PERIODS * period / dt / every)
    omega = 2.0 * math.pi / period
    return BendingPlan(specimen=specimen, loading=loading, span=span, settle_steps=settle,
                       ramp_steps=ramp, every=every,
                       settle_damping=specimen.chain.sphere_mass * omega, supports=supports)


def groove(chain_contact_radius: float) -> tuple[float, float, float]:
    """(half-width, depth, height of a resting sphere's centre above the groove bottom) of the
    supports' V-groove for a chain of this contact radius."""
    half = GROOVE_HALF_WIDTH_CONTACT_RADII * chain_contact_radius
    flank = math.radians(GROOVE_FLANK_DEG)
    return half, half * math.tan(flank), chain_contact_radius / math.cos(flank)


def write_deck(plan: BendingPlan, workdir: Path) -> Path:
    chain = plan.specimen.chain
    rc = chain.contact_radius
    n = chain.sphere_count
    m = CATCH_MARGIN_M  # catch walls this far inside the box: a fast fragment that
    # penetrates a soft straw-steel contact must still be inside the box
    half = chain.length / 2.0 + 0.02 + m
    depth = plan.loading.travel + 2.0 * (SUPPORT_RADIUS_M + rc) + 0.03 + m
    box = dp.Box((-half, -0.02 - m, -depth), (half, 0.02 + m, 0.03 + m + plan.loading.travel))
    centres = np.zeros((n, 3))
    centres[:, 0] = plan.specimen.x_positions()
    dp.write_data(workdir / dp.DATA_FILE, chain, [centres], box)
    width = FIXTURE_WIDTH_M
    files = {
        "indenter": meshes.write(meshes.y_cylinder(0.0, rc + INDENTER_RADIUS_M,
                                                   INDENTER_RADIUS_M, width, flat_up=False),
                                 workdir / "indenter.stl", "indenter"),
    }
    half, deep, lift = groove(rc)
    for name, x in (("support1", -plan.span / 2.0), ("support2", plan.span / 2.0)):
        files[name] = meshes.write(
            meshes.grooved_y_cylinder(x, -lift - SUPPORT_RADIUS_M, SUPPORT_RADIUS_M, deep,
                                      half, width),
            workdir / f"{name}.stl", name)
    mid = plan.specimen.centre_index + 1
    s1 = plan.specimen.index_at(-plan.span / 2.0) + 1
    s2 = plan.specimen.index_at(plan.span / 2.0) + 1
    # pins: the support spheres keep their x and y (they start at rest) and rotate freely
    pins = ([f"group pins id {s1} {s2}", "fix pins pins setforce 0.0 0.0 NULL"]
            if plan.supports == "pinned" else [])
    lo, hi = box.lo, box.hi
    lines = [
        "# demdoe virtual three-point bending: rendered, do not edit",
        *dp.header(dp.DATA_FILE, plan.loading.time_step, 0.5 * rc,
                   piece_spheres=chain.sphere_count),
        *dp.contact(plan.specimen.params, chain),
        "fix indenter all mesh/surface/stress file indenter.stl type 2",
        f"fix support1 all mesh/surface file support1.stl type {dp.ROLLER_TYPE}",
        f"fix support2 all mesh/surface file support2.stl type {dp.ROLLER_TYPE}",
        f"fix walls all wall/gran {dp.wall_model()} mesh n_meshes 3 meshes indenter "
        "support1 support2",
        # catch walls: broken pieces fall onto a floor instead of leaving the box
        *[f"fix catch{i} all wall/gran {dp.wall_model()} primitive type 2 {kind} {dp.g(pos)}"
          for i, (kind, pos) in enumerate((("zplane", lo[2] + m), ("xplane", lo[0] + m),
                                           ("xplane", hi[0] - m), ("yplane", lo[1] + m),
                                           ("yplane", hi[1] - m)))],
        "fix integr all nve/sphere",
        *pins,
        f"fix grav all gravity {dp.g(dp.GRAVITY)} vector 0 0 -1",
        # a fracture releases the stored bending energy: fragments may fly out of the box,
        # which ends nothing we measure; losing a sphere before any bond broke is an error
        # (checked in analyse)
        "thermo_modify lost ignore",
        f"thermo {max(1, plan.settle_steps)}",
        "# settle on the supports (indenter touching) under gravity, damped to rest",
        f"fix settle all viscous {dp.g(plan.settle_damping)}",
        f"run {plan.settle_steps}",
        "unfix settle",
        # speed ramps from 0 to full over ramp_steps: min(1, a) = (1 + a - |1 - a|) / 2
        f"variable ramp equal (step-{plan.settle_steps})/{plan.ramp_steps}",
        f"variable vz equal {dp.g(-plan.loading.speed)}*0.5*(1+v_ramp-abs(1-v_ramp))",
        "variable zero equal 0",
        "fix push all move/mesh mesh indenter linear/variable v_zero v_zero v_vz",
        "variable load equal f_indenter[3]",
        f"variable zmid equal z[{mid}]",
        f"variable zs1 equal z[{s1}]",
        f"variable zs2 equal z[{s2}]",
        "variable natoms equal atoms",
        "compute ke all ke",
        "compute erot all erotate/sphere",
        record_fix("rec", plan.every, SERIES_FILE,
                   ["v_load", "v_zmid", "v_zs1", "v_zs2", "c_ke", "c_erot", "c_bonds[2]",
                    "c_bonds[7]", "v_natoms"]),
        f"thermo {max(1, plan.loading.steps // 20)}",
        f"run {plan.loading.steps}",
    ]
    deck = workdir / "in.bending"
    deck.write_text("\n".join(lines) + "\n", encoding="ascii")
    return deck


def run_bending(params: DemParameters, fid: CalibrationFidelity, workdir: Path, *,
                time_step: float | None = None, max_deflection: float | None = None,
                supports: str = "rollers", timeout_s: float = 600.0,
                cancel: threading.Event | None = None) -> VirtualTestResult:
    """Plan, run and analyse one bending test in ``workdir``."""
    plan = plan_bending(params, fid, time_step=time_step, max_deflection=max_deflection,
                        supports=supports)
    workdir.mkdir(parents=True, exist_ok=True)
    deck = write_deck(plan, workdir)
    run_liggghts(deck, workdir, timeout_s=timeout_s, cancel=cancel,
                 allow_lost_atoms=True)
    return analyse(plan, workdir, fid.name)


def analyse(plan: BendingPlan, workdir: Path, fidelity: str) -> VirtualTestResult:
    s = read_series(workdir / SERIES_FILE, COLUMNS)
    check_no_loss_before_break(s["atoms"], s["broken"], plan.specimen.chain.sphere_count)
    # window means: a window ending at step n is centred (every - 1) / 2 steps earlier
    cross = plan.crosshead(s["step"] - plan.settle_steps - (plan.every - 1) / 2.0)
    load = s["load"]
    # the indenter touches from the start (preloaded by the overhangs' weight): the first
    # window is the reference state
    deflection = 0.5 * (s["zs1"] + s["zs2"]) - s["zmid"]
    deflection = deflection - deflection[0]
    cross = cross - cross[0]
    first = 0
    props = plan.specimen.chain.properties()
    window = LINEAR_WINDOW_SPAN_FRACTION * plan.span
    k, b = initial_stiffness(deflection[first:], load[first:], window)
    kc, _ = initial_stiffness(cross[first:], load[first:], window)
    stages = detect_stages(deflection[first:], load[first:], k, b, window,
                           broken=s["broken"][first:])
    work = work_done(cross, load)
    peak = first + int(np.argmax(load[first:]))
    kinetic = s["ke"] + s["erot"]
    qs_ratio = float(kinetic[first:peak + 1].max() / work[peak]) if work[peak] > 0 else math.nan
    breaks = read_breaks(workdir / dp.BREAKS_FILE)
    span = plan.span
    ei_theory = props.bending_stiffness
    figures: dict[str, Any] = {
        "peak_load_n": stages.peak_load,
        "displacement_at_peak_mm": stages.peak_displacement * 1000.0,
        "initial_stiffness_n_per_mm": k / 1000.0,
        "ei_simulated_n_m2": k * span**3 / 48.0,
        "ei_beam_theory_n_m2": ei_theory,
        "ei_relative_error": k * span**3 / 48.0 / ei_theory - 1.0,
        "fractured": stages.fracture,
        "three_stages": stages.has_three_stages,
        "crosshead_displacement_at_peak_mm": float(cross[peak]) * 1000.0,
        "crosshead_stiffness_n_per_mm": kc / 1000.0,
        "kinetic_to_work_ratio": qs_ratio,
        "bonds_broken": len(breaks),
        "peak_load_beam_theory_n": 4.0 * props.peak_moment / span,
        "supports": plan.supports,
        "kink_moment_n_m": None if props.kink is None else props.kink.moment,
        "kinked": bool(s["kinked"].max() > 0 or any(b_.mode == "kink" for b_ in breaks)),
        "peak_moment_to_elastica_limit": (props.peak_moment * span / ei_theory
                                          / ELASTICA_MAX_MOMENT),
        "slid_through": bool(not stages.fracture and plan.supports == "rollers"
                             and stages.drop_fraction > 0.05),
    }
    notes = []
    if not stages.fracture:
        notes.append(f"no fracture within {plan.loading.travel * 1000:.3g} mm of travel: "
                     f"beam theory puts it at {figures['peak_load_beam_theory_n']:.3g} N, "
                     f"{4 * props.peak_moment / span / (48 * ei_theory / span**3) * 1e3:.3g}"
                     " mm deflection")
    if (not stages.fracture and plan.supports == "rollers"
            and figures["peak_moment_to_elastica_limit"] > 1.0):
        notes.append(
            f"this straw cannot break on simple supports {span * 1e3:.3g} mm apart: its "
            f"peak moment is {figures['peak_moment_to_elastica_limit']:.2f}x the largest "
            f"moment a simply supported elastica takes ({ELASTICA_MAX_MOMENT} EI / span); it "
            "slides in over the rollers instead (supports='pinned' holds it)")
    if not qs_ratio < 0.05:
        notes.append(f"kinetic energy reached {qs_ratio:.2g} of the work: not quasi-static")
    rows = [[float(cross[i]) * 1e3, float(deflection[i]) * 1e3, float(load[i]),
             float(work[i]), float(kinetic[i]), float(s["broken"][i])]
            for i in range(first, len(load))]
    csv_path = write_csv(workdir / "bending_curve.csv",
                         ["crosshead_mm", "deflection_mm", "load_n", "work_j", "kinetic_j",
                          "bonds_broken"], rows)
    marks = [(stages.peak_displacement * 1e3, "peak")]
    if stages.linear_end is not None:
        marks.append((stages.linear_end * 1e3, "end of linear"))
    plot = plot_curve(workdir / "bending_curve.svg", [r[1] for r in rows], [r[2] for r in rows],
                      title="virtual three-point bending", xlabel="mid-span deflection (mm)",
                      ylabel="load (N)", marks=marks, line=(k / 1000.0, b))
    return VirtualTestResult(
        test="bending", fidelity=fidelity, figures=figures,
        curve=[[r[1], r[2]] for r in rows],
        details={"stages": stages.as_dict(), "loading": plan.loading.as_dict(),
                 "specimen": _specimen_dict(plan.specimen, span),
                 "supports": _supports_dict(plan),
                 "breaks": [b_.as_dict() for b_ in breaks[:20]]},
        notes=notes, files={"curve_csv": csv_path.name, "plot": plot.name,
                            "deck": "in.bending", "log": "log.liggghts"})


def _supports_dict(plan: BendingPlan) -> dict[str, float | str]:
    half, deep, _ = groove(plan.specimen.chain.contact_radius)
    return {"kind": plan.supports, "radius_mm": SUPPORT_RADIUS_M * 1e3,
            "groove_flank_deg": GROOVE_FLANK_DEG, "groove_half_width_mm": half * 1e3,
            "groove_depth_mm": deep * 1e3, "width_mm": FIXTURE_WIDTH_M * 1e3,
            "indenter_radius_mm": INDENTER_RADIUS_M * 1e3}


def _specimen_dict(specimen: Specimen, span: float) -> dict[str, float]:
    c = specimen.chain
    return {"length_mm": c.length * 1e3, "span_mm": span * 1e3, "spheres": c.sphere_count,
            "sphere_radius_mm": c.geometric_radius * 1e3,
            "contact_radius_mm": c.contact_radius * 1e3, "bond_radius_mm": c.bond.radius * 1e3,
            "kn_n_m3": c.bond.normal_stiffness, "kt_n_m3": c.bond.tangential_stiffness,
            "sigma_max_pa": c.bond.normal_strength, "tau_max_pa": c.bond.tangential_strength}
