"""Angle of repose of a heap of short wet straw pieces (the study's check of its adhesion).

Pieces of straw (chains of ``PIECE_SPHERES`` bonded spheres, the fidelity's sphere size, the
study's straw per length) are stacked in a loose crossed lattice inside a cylinder on a steel
floor, fall and settle, then the cylinder is removed at once (a collapse test: the fast
variant of the lifted-cylinder test, seconds at smoke fidelity) and the heap spreads until
it stops. Straw-straw adhesion is the JKR surface energy mapped to ``cohesion sjkr2``
(solver/dem/adhesion.py), at this fidelity's contact radius.

Caveat, reported in every result: coarse-graining keeps the mass per length, not the ratio
of adhesion to weight per contact, so a coarse heap's angle is not the study-size heap's;
calibrate gamma at the fidelity the device runs use.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from solver.dem.calibration import deckparts as dp
from solver.dem.calibration.heap import heap_profile
from solver.dem.calibration.plots import plot_curve
from solver.dem.calibration.presets import CalibrationFidelity
from solver.dem.calibration.results import VirtualTestResult, write_csv
from solver.dem.materials import DemParameters
from solver.dem.runner import run_liggghts
from solver.dem.straw import StrawChain, build_chain, study_target
from solver.dem.timestep import chain_time_steps, choose_time_step

PIECE_SPHERES = 3
CYLINDER_RADIUS_PIECES = 2.2
"""Cylinder radius in piece lengths: a few pieces across, several layers high."""
IMPACT_VELOCITY = 1.0  # m/s, fall speed of a piece in the heap, for the contact limit
SETTLE_S = 0.15
COLLAPSE_S = 0.45
FINAL_DUMP = "heap.dump"


@dataclass(frozen=True)
class ReposePlan:
    chain: StrawChain
    params: DemParameters
    surface_energy: float
    cohesion: float  # sjkr2 k, J/m^3
    pieces: list[np.ndarray]
    cylinder_radius: float
    dt: float
    settle_steps: int
    collapse_steps: int


def _piece_chain(params: DemParameters, fid: CalibrationFidelity) -> StrawChain:
    target = study_target(params)
    r = fid.sphere_radius_m
    ratio = params.sphere_contact_radius / params.sphere_geometric_radius
    length = PIECE_SPHERES * 2.0 * r
    piece = replace(target, length=length, mass=target.mass * length / target.length)
    return build_chain(piece, r, r * ratio)


def _lattice(chain: StrawChain, count: int, radius: float) -> list[np.ndarray]:
    """Pieces in crossed layers (x, then y) inside a circle of ``radius``, bottom up."""
    d = 2.0 * chain.contact_radius * 1.15
    along = chain.length + d * 0.5
    pieces: list[np.ndarray] = []
    layer = 0
    while len(pieces) < count:
        z = d * (layer + 0.5) + 0.002
        rows = np.arange(-radius, radius, d) + d / 2
        cols = np.arange(-radius, radius, along) + along / 2
        for a in rows:
            for b in cols:
                start = np.array([b - chain.length / 2, a, z])
                direction = (1.0, 0.0, 0.0)
                if layer % 2:
                    start, direction = np.array([a, b - chain.length / 2, z]), (0.0, 1.0, 0.0)
                centres = chain.positions(start, direction)
                if np.all(np.hypot(centres[:, 0], centres[:, 1]) < radius - chain.contact_radius):
                    pieces.append(centres)
                if len(pieces) == count:
                    return pieces
        layer += 1
    return pieces


def plan_repose(params: DemParameters, fid: CalibrationFidelity, *,
                surface_energy: float | None = None,
                time_step: float | None = None) -> ReposePlan:
    chain = _piece_chain(params, fid)
    gamma = params.jkr_surface_energy_straw_straw if surface_energy is None else surface_energy
    cohesion = dp.cohesion_density(params, chain, gamma)
    report = chain_time_steps(chain, params, IMPACT_VELOCITY)
    dt = choose_time_step(report, time_step)
    radius = CYLINDER_RADIUS_PIECES * chain.length
    pieces = _lattice(chain, fid.heap_pieces, radius)
    return ReposePlan(chain=chain, params=params, surface_energy=gamma, cohesion=cohesion,
                      pieces=pieces, cylinder_radius=radius, dt=dt,
                      settle_steps=math.ceil(SETTLE_S / dt), collapse_steps=math.ceil(
                          COLLAPSE_S / dt))


def write_deck(plan: ReposePlan, workdir: Path) -> Path:
    top = max(float(p[:, 2].max()) for p in plan.pieces) + 0.05
    span = plan.cylinder_radius * 4.0
    box = dp.Box((-span, -span, -0.01), (span, span, top))
    dp.write_data(workdir / dp.DATA_FILE, plan.chain, plan.pieces, box)
    wm = dp.wall_model()
    lines = [
        "# demdoe virtual angle-of-repose test (collapse of a cylinder of straw pieces)",
        *dp.header(dp.DATA_FILE, plan.dt, 0.5 * plan.chain.contact_radius,
                   piece_spheres=plan.chain.sphere_count),
        *dp.contact(plan.params, plan.chain, cohesion=plan.cohesion),
        f"fix floor all wall/gran {wm} primitive type {dp.STEEL_TYPE} zplane 0.0",
        *[f"fix side{i} all wall/gran {wm} primitive type {dp.STEEL_TYPE} {kind} {dp.g(pos)}"
          for i, (kind, pos) in enumerate((("xplane", -span + 0.01), ("xplane", span - 0.01),
                                           ("yplane", -span + 0.01), ("yplane", span - 0.01)))],
        f"fix tube all wall/gran {wm} primitive type {dp.STEEL_TYPE} zcylinder "
        f"{dp.g(plan.cylinder_radius)} 0 0",
        "fix integr all nve/sphere",
        f"fix grav all gravity {dp.g(dp.GRAVITY)} vector 0 0 -1",
        "compute ke all ke",
        "thermo_style custom step atoms c_ke c_bonds[2]",
        f"thermo {max(1, plan.settle_steps // 5)}",
        f"run {plan.settle_steps}",
        "unfix tube",
        f"run {plan.collapse_steps}",
        f"write_dump all custom {FINAL_DUMP} id mol x y z radius",
    ]
    deck = workdir / "in.repose"
    deck.write_text("\n".join(lines) + "\n", encoding="ascii")
    return deck


def _read_dump(path: Path) -> np.ndarray:
    lines = path.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("ITEM: ATOMS")) + 1
    return np.array([line.split() for line in lines[start:] if line.strip()], dtype=float)


def run_repose(params: DemParameters, fid: CalibrationFidelity, workdir: Path, *,
               surface_energy: float | None = None, time_step: float | None = None,
               timeout_s: float = 600.0, cancel: threading.Event | None = None
               ) -> VirtualTestResult:
    plan = plan_repose(params, fid, surface_energy=surface_energy, time_step=time_step)
    workdir.mkdir(parents=True, exist_ok=True)
    deck = write_deck(plan, workdir)
    outcome = run_liggghts(deck, workdir, timeout_s=timeout_s, cancel=cancel)
    data = _read_dump(workdir / FINAL_DUMP)
    profile = heap_profile(data[:, 2:5], data[:, 5], 0.0, plan.chain.contact_radius)
    rows = [[float(r) * 1e3, float(h) * 1e3] for r, h in zip(profile.radius, profile.height,
                                                              strict=True) if math.isfinite(h)]
    csv_path = write_csv(workdir / "heap_profile.csv", ["radius_mm", "height_mm"], rows)
    plot = plot_curve(workdir / "heap_profile.svg", [r[0] for r in rows], [r[1] for r in rows],
                      title=f"heap profile, angle {profile.angle_deg:.1f} deg",
                      xlabel="radius (mm)", ylabel="height (mm)",
                      marks=[(profile.flank[0] * 1e3, "flank"), (profile.flank[1] * 1e3, "")])
    figures: dict[str, Any] = {
        "angle_deg": profile.angle_deg,
        "heap_height_mm": float(np.nanmax(profile.height)) * 1e3,
        "surface_energy_j_m2": plan.surface_energy,
        "cohesion_energy_density_j_m3": plan.cohesion,
        "pieces": len(plan.pieces), "spheres": len(data),
    }
    return VirtualTestResult(
        test="repose", fidelity=fid.name, figures=figures, curve=rows,
        details={"time_step_s": plan.dt, "wall_time_s": outcome.wall_time_s,
                 "flank_mm": [profile.flank[0] * 1e3, profile.flank[1] * 1e3],
                 "piece_length_mm": plan.chain.length * 1e3},
        notes=["coarse spheres change adhesion per weight: calibrate gamma at the fidelity "
               "the device runs use"],
        files={"profile_csv": csv_path.name, "plot": plot.name, "deck": "in.repose",
               "log": "log.liggghts", "final_dump": FINAL_DUMP})
