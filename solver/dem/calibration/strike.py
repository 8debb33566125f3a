"""A blade strike: one straw sphere thrown at a steel plate, to see whether it stops in front.

Why: a preset's contact must hold a blade strike at tip speed, or a run measures spheres
passing through steel (solver/dem/contact_stiffening.py). This runs the device's own contact
(Hertz with tangential history, the straw-blade restitution and friction, a mesh plate as
thick as a flail) on a single sphere of the given chain, with no gravity and no bonds, and
records its centre every step. The deepest measured overlap can be set beside the elastic
Hertz prediction (damping only makes it shallower).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from solver.dem.calibration import deckparts as dp
from solver.dem.calibration import meshes
from solver.dem.calibration.series import read_series, record_fix
from solver.dem.materials import DemParameters, effective_modulus
from solver.dem.runner import run_liggghts
from solver.dem.straw import StrawChain
from solver.dem.timestep import hertz_contact_time

PLATE_THICKNESS_M = 0.008
"""As the default flail plate (geometry blade_thickness_m)."""
STEPS_PER_CONTACT = 60
SERIES_FILE = "strike.txt"
COLUMNS = ("x", "vx", "atoms")


@dataclass(frozen=True)
class StrikeResult:
    """What happened to the sphere. Distances are of its centre from the plate's face, as
    fractions of its contact radius: 1 touching, 0 on the face, negative past it."""

    velocity_m_s: float
    deepest_overlap_fraction: float  # 1 - closest approach; > 1: the centre crossed the face
    passed_through: bool
    rebound_velocity_m_s: float  # along the strike's direction; negative: it came back


def blade_strike(chain: StrawChain, params: DemParameters, velocity: float, workdir: Path, *,
                 timeout_s: float = 120.0,
                 cancel: threading.Event | None = None) -> StrikeResult:
    """Throw one sphere of ``chain`` (its mass and contact radius) at ``velocity`` straight
    at a plate, with the contact modulus of ``params``, and follow it until it is clear."""
    workdir.mkdir(parents=True, exist_ok=True)
    rc = chain.contact_radius
    e_s, nu_s = params.straw_youngs_modulus, params.straw_poisson_ratio
    e_star = effective_modulus(e_s, nu_s, params.blade_youngs_modulus,
                               params.blade_poisson_ratio)
    contact = hertz_contact_time(chain.sphere_mass, rc, e_star, velocity)
    dt = contact / STEPS_PER_CONTACT
    start = rc * 1.05
    # to the plate, through the contact, then the time to fly a radius back (or on)
    steps = int((start / velocity + contact + 2.0 * rc / velocity) / dt) + 1
    t = PLATE_THICKNESS_M
    side = 40.0 * rc
    meshes.write(meshes.blade(t / 2.0, -side / 2.0, t, side, side),
                 workdir / "plate.stl", "plate")
    box = dp.Box((-10.0 * rc, -side, -side), (t + 10.0 * rc, side, side))
    dp.write_data(workdir / dp.DATA_FILE, chain, [np.array([[-start, 0.0, 0.0]])], box)
    lines = [
        "# demdoe blade strike: rendered, do not edit",
        *dp.header(dp.DATA_FILE, dt, 0.5 * rc, piece_spheres=1),
        *dp.contact(params, chain),
        "fix plate all mesh/surface file plate.stl type 2",
        f"fix walls all wall/gran {dp.wall_model()} mesh n_meshes 1 meshes plate",
        "fix integr all nve/sphere",
        f"velocity all set {dp.g(velocity)} 0 0",
        "thermo_modify lost ignore",
        "variable px equal x[1]",
        "variable pv equal vx[1]",
        "variable natoms equal atoms",
        record_fix("rec", 1, SERIES_FILE, ["v_px", "v_pv", "v_natoms"]),
        f"thermo {steps}",
        f"run {steps}",
    ]
    deck = workdir / "in.strike"
    deck.write_text("\n".join(lines) + "\n", encoding="ascii")
    run_liggghts(deck, workdir, timeout_s=timeout_s, cancel=cancel, allow_lost_atoms=True)
    s = read_series(workdir / SERIES_FILE, COLUMNS)
    here = s["atoms"] > 0.5
    gap = -s["x"][here] / rc  # centre to face, in radii
    return StrikeResult(
        velocity_m_s=velocity,
        deepest_overlap_fraction=float(1.0 - gap.min()),
        passed_through=bool(gap.min() < 0.0 or not here.all()),
        rebound_velocity_m_s=float(s["vx"][here][-1]),
    )
