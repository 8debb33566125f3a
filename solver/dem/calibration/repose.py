"""Angle of repose of a heap of short wet straw pieces (the study's check of its adhesion).

Pieces of straw (chains of ``PIECE_SPHERES`` bonded spheres, the fidelity's sphere size, the
study's straw per length) are stacked in a loose crossed lattice inside a cylinder on a steel
floor, fall and settle, then the cylinder is removed at once (a collapse test: the fast
variant of the lifted-cylinder test, seconds at smoke fidelity) and the heap spreads until
it stops. Straw-straw adhesion is the JKR surface energy mapped to ``cohesion sjkr2``
(solver/dem/adhesion.py), at this fidelity's contact radius.

One run pours the fidelity's ``repose_heaps`` heaps side by side, far enough apart not to
touch, each from its own packing (the lattice turned and shifted at random, seeded), and the
angle is their mean, with its standard error. Why: a heap of a few hundred pieces is
chaotic. Whether its edge stands or slumps is decided by a few pieces, so one heap's angle
scatters by +-15 deg between neighbouring surface energies, and the first version's lattice,
square to the cylinder's axes, stood at an edge angle of ~43 deg even when dry (13 deg for
turned packings; docs/calibration.md). The mean over heaps is what rises with gamma.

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
from solver.dem.calibration.heap import heap_profile, mean_profile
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
HEAP_SPACING_RADII = 6.0
"""Distance between neighbouring heaps' centres, in cylinder radii. Measured at smoke (12
heaps): a dry heap's farthest sphere lies 2.7 radii from its axis on average, 3.3 at most
(2.3 / 3.1 at 0.05 J/m^2), so only a stray piece of one heap could reach another's."""
PACKING_SEED = 0
"""Seed of the heaps' packings (each lattice turned and shifted at random): fixed, so a
repose run, and a calibration made of them, repeats."""
SETTLE_S = 0.15
COLLAPSE_S = 0.45
FINAL_DUMP = "heap.dump"


@dataclass(frozen=True)
class ReposePlan:
    chain: StrawChain
    params: DemParameters
    surface_energy: float
    cohesion: float  # sjkr2 k, J/m^3
    pieces: list[np.ndarray]  # heap after heap, ``pieces_per_heap`` each
    centres: list[tuple[float, float]]  # each heap's cylinder axis (x, y), m
    cylinder_radius: float
    dt: float
    settle_steps: int
    collapse_steps: int

    @property
    def pieces_per_heap(self) -> int:
        return len(self.pieces) // len(self.centres)


def _piece_chain(params: DemParameters, fid: CalibrationFidelity) -> StrawChain:
    target = study_target(params)
    r = fid.sphere_radius_m
    ratio = params.sphere_contact_radius / params.sphere_geometric_radius
    length = PIECE_SPHERES * 2.0 * r
    piece = replace(target, length=length, mass=target.mass * length / target.length)
    return build_chain(piece, r, r * ratio)


def _lattice(chain: StrawChain, count: int, radius: float,
             rng: np.random.Generator) -> list[np.ndarray]:
    """Pieces in crossed layers inside a circle of ``radius`` about the origin, bottom up:
    each layer's pieces parallel, the next layer's at right angles; the first layer's
    direction and every layer's offset drawn from ``rng``."""
    d = 2.0 * chain.contact_radius * 1.15
    along = chain.length + d * 0.5
    turn = float(rng.uniform(0.0, 2.0 * math.pi))
    pieces: list[np.ndarray] = []
    layer = 0
    while len(pieces) < count:
        z = d * (layer + 0.5) + 0.002
        angle = turn + 0.5 * math.pi * layer
        axis = np.array([math.cos(angle), math.sin(angle)])
        across = np.array([-axis[1], axis[0]])
        rows = np.arange(-radius - d, radius + d, d) + float(rng.uniform(0.0, d))
        cols = np.arange(-radius - along, radius + along, along) + float(rng.uniform(0.0, along))
        for a in rows:
            for b in cols:
                start = (b - chain.length / 2) * axis + a * across
                centres = chain.positions(np.array([start[0], start[1], z]),
                                          (float(axis[0]), float(axis[1]), 0.0))
                if np.all(np.hypot(centres[:, 0], centres[:, 1]) < radius - chain.contact_radius):
                    pieces.append(centres)
                if len(pieces) == count:
                    return pieces
        layer += 1
    return pieces


def _heap_centres(heaps: int, spacing: float) -> list[tuple[float, float]]:
    """Heaps on a square grid, ``spacing`` apart, centred on the origin."""
    side = math.ceil(math.sqrt(heaps))
    offset = 0.5 * (side - 1) * spacing
    return [((k % side) * spacing - offset, (k // side) * spacing - offset)
            for k in range(heaps)]


def plan_repose(params: DemParameters, fid: CalibrationFidelity, *,
                surface_energy: float | None = None,
                time_step: float | None = None) -> ReposePlan:
    chain = _piece_chain(params, fid)
    gamma = params.jkr_surface_energy_straw_straw if surface_energy is None else surface_energy
    cohesion = dp.cohesion_density(params, chain, gamma)
    report = chain_time_steps(chain, params, IMPACT_VELOCITY)
    dt = choose_time_step(report, time_step)
    radius = CYLINDER_RADIUS_PIECES * chain.length
    rng = np.random.default_rng(PACKING_SEED)
    centres = _heap_centres(fid.repose_heaps, HEAP_SPACING_RADII * radius)
    pieces = []
    for cx, cy in centres:
        heap = _lattice(chain, fid.heap_pieces, radius, rng)
        pieces += [p + np.array([cx, cy, 0.0]) for p in heap]
    return ReposePlan(chain=chain, params=params, surface_energy=gamma, cohesion=cohesion,
                      pieces=pieces, centres=centres,
                      cylinder_radius=radius, dt=dt,
                      settle_steps=math.ceil(SETTLE_S / dt), collapse_steps=math.ceil(
                          COLLAPSE_S / dt))


def write_deck(plan: ReposePlan, workdir: Path) -> Path:
    top = max(float(p[:, 2].max()) for p in plan.pieces) + 0.05
    span = max(max(abs(cx), abs(cy)) for cx, cy in plan.centres) + plan.cylinder_radius * 4.0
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
        *[f"fix tube{k} all wall/gran {wm} primitive type {dp.STEEL_TYPE} zcylinder "
          f"{dp.g(plan.cylinder_radius)} {dp.g(cx)} {dp.g(cy)}"
          for k, (cx, cy) in enumerate(plan.centres)],
        "fix integr all nve/sphere",
        f"fix grav all gravity {dp.g(dp.GRAVITY)} vector 0 0 -1",
        "compute ke all ke",
        "thermo_style custom step atoms c_ke c_bonds[2]",
        f"thermo {max(1, plan.settle_steps // 5)}",
        f"run {plan.settle_steps}",
        *[f"unfix tube{k}" for k in range(len(plan.centres))],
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
    heap_of = (data[:, 1].astype(int) - 1) // plan.pieces_per_heap
    profiles = [heap_profile(data[heap_of == k, 2:5], data[heap_of == k, 5], 0.0,
                             plan.chain.contact_radius) for k in range(len(plan.centres))]
    angles = np.array([p.angle_deg for p in profiles])
    angle = float(angles.mean())
    se = float(angles.std(ddof=1) / math.sqrt(len(angles))) if len(angles) > 1 else math.nan
    mids, mean_height = mean_profile(profiles)
    rows = [[float(r) * 1e3, float(h) * 1e3] for r, h in zip(mids, mean_height, strict=True)
            if math.isfinite(h)]
    flank = (float(np.mean([p.flank[0] for p in profiles])),
             float(np.mean([p.flank[1] for p in profiles])))
    csv_path = write_csv(workdir / "heap_profile.csv", ["radius_mm", "height_mm"], rows)
    plot = plot_curve(workdir / "heap_profile.svg", [r[0] for r in rows], [r[1] for r in rows],
                      title=f"mean profile of {len(profiles)} heaps, angle {angle:.1f} "
                            f"+- {se:.1f} deg",
                      xlabel="radius (mm)", ylabel="height (mm)",
                      marks=[(flank[0] * 1e3, "flank"), (flank[1] * 1e3, "")])
    figures: dict[str, Any] = {
        "angle_deg": angle,
        "angle_se_deg": se,
        "heap_angles_deg": [float(a) for a in angles],
        "heaps": len(profiles),
        "heap_height_mm": float(np.mean([np.nanmax(p.height) for p in profiles])) * 1e3,
        "surface_energy_j_m2": plan.surface_energy,
        "cohesion_energy_density_j_m3": plan.cohesion,
        "pieces": len(plan.pieces), "spheres": len(data),
    }
    return VirtualTestResult(
        test="repose", fidelity=fid.name, figures=figures, curve=rows,
        details={"time_step_s": plan.dt, "wall_time_s": outcome.wall_time_s,
                 "flank_mm": [flank[0] * 1e3, flank[1] * 1e3],
                 "piece_length_mm": plan.chain.length * 1e3},
        notes=["coarse spheres change adhesion per weight: calibrate gamma at the fidelity "
               "the device runs use"],
        files={"profile_csv": csv_path.name, "plot": plot.name, "deck": "in.repose",
               "log": "log.liggghts", "final_dump": FINAL_DUMP})
