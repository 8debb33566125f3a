"""Rendering the LIGGGHTS input deck of one run from its plan.

Only numbers from the validated plan and file names chosen by us enter the deck, so no user
text can reach LIGGGHTS. Sections are rendered by small functions in deck order; every
physics switch owns exactly one of them (or one line in one), marked ``# switch:`` so a
reader (and the tests) can see what a switch changed. Commands and syntax are LIGGGHTS
3.8's (docs in /usr/share/doc/liggghts) plus our ``bond_style parallel``
(docs/liggghts-build.md).
"""

from __future__ import annotations

from dataclasses import dataclass

from solver.dem.deckfmt import bond_coeff, g
from solver.dem.geometry import GeometryFiles
from solver.dem.geometry.layout import Layout
from solver.dem.model.datafile import SimulationBox, atom_id, batch_file, first_parked
from solver.dem.model.feed import Batch, FeedPlan
from solver.dem.model.plan import RunPlan
from solver.dem.parallel import decompose

GRAVITY = 9.81
TORQUE_FILE = "torque.txt"
ENERGY_FILE = "energy.txt"
BREAKS_FILE = "bond_breaks.txt"
DUMP_FILE = "dump/straw.dump"
FINAL_DUMP = "final.dump"
DATA_FILE = "straws.data"
THERMO_LINES = 50
"""Thermo rows over the run (the log stays small; the CSVs carry the time series)."""
TIMESTEP_CHECK_EVERY_S = 0.005


@dataclass(frozen=True)
class DeckInputs:
    """Files and regions the deck refers to (relative to the run directory)."""

    geometry: GeometryFiles
    mesh_files: dict[str, str]  # part name -> path relative to the run directory
    box: SimulationBox


def _header(plan: RunPlan, box: SimulationBox) -> list[str]:
    spec = plan.spec
    y = "p" if plan.geometry.ends == "periodic" else "f"
    return [
        "# demdoe straw-chopper deck, rendered from a validated run plan: do not edit.",
        f"# factors: rotor {g(spec.rotor_speed_rpm)} rpm, forward {g(spec.forward_speed_m_s)}"
        f" m/s, clearance {g(spec.clearance_cm)} cm; fidelity {plan.fidelity.name}; "
        f"seed {spec.seed}",
        "units           si",
        # LIGGGHTS refuses E outside 5 MPa..1 GPa unless told: straw is 2.8 MPa, steel 205 GPa
        "soft_particles  yes",
        "hard_particles  yes",
        "atom_style      hybrid granular bond",
        # no spatial sort: a straw's spheres stay in the data file's chain order, which the
        # bond style's four-bond blocks load as rows (docs/device-record.md, "Cost")
        "atom_modify     map array sort 0 0.0",
        f"boundary        f {y} f",
        "newton          off on",  # pair off (granular history), bond on (ours)
        *decompose(plan).deck_lines(),  # ranks: processors grid and ghost cutoff
        f"read_data       {DATA_FILE}",
        f"neighbor        {g(plan.fidelity.neighbor_skin_m)} bin",
        # bonded neighbours overlap at rest and granular lists ignore special_bonds
        "neigh_modify    delay 0 exclude molecule all" + (
            "" if plan.fidelity.neighbor_bin_m is None
            else f" binsize {g(plan.fidelity.neighbor_bin_m)}"),
        f"timestep        {g(plan.time_step_s)}",
    ]


def _pairs(values: tuple[tuple[float, ...], ...]) -> str:
    return " ".join(g(v) for row in values for v in row)


def _materials(plan: RunPlan) -> list[str]:
    m = plan.materials
    lines = [
        "# materials: type 1 straw, 2 blade steel, 3 ground",
        "fix m_e all property/global youngsModulus peratomtype "
        + " ".join(g(v) for v in m.youngs_modulus),
        "fix m_nu all property/global poissonsRatio peratomtype "
        + " ".join(g(v) for v in m.poisson_ratio),
        f"fix m_cor all property/global coefficientRestitution peratomtypepair 3 "
        f"{_pairs(m.restitution)}",
        f"fix m_mu all property/global coefficientFriction peratomtypepair 3 "
        f"{_pairs(m.friction)}",
        f"fix m_rr all property/global coefficientRollingFriction peratomtypepair 3 "
        f"{_pairs(m.rolling_friction)}",
    ]
    return lines


def _adhesion(plan: RunPlan) -> tuple[list[str], str]:
    """switch wet_adhesion: the cohesion energy density table and the pair keyword."""
    if not plan.spec.physics.wet_adhesion.enabled:
        return ["# switch: wet_adhesion off"], ""
    k = plan.materials.cohesion_energy_density
    return ["# switch: wet_adhesion on (JKR pull-off 1.5 pi gamma R* via sjkr2)",
            f"fix m_coh all property/global cohesionEnergyDensity peratomtypepair 3 "
            f"{_pairs(k)}"], " cohesion sjkr2"


def _contact(plan: RunPlan) -> list[str]:
    adhesion, keyword = _adhesion(plan)
    b = plan.chain.bond
    scale = plan.bond_scale
    moist = ("# switch: moisture_bonds on: stiffness x " + g(scale["stiffness"])
             + ", strength x " + g(scale["strength"])
             if plan.spec.physics.moisture_bonds.enabled else "# switch: moisture_bonds off")
    return [
        *adhesion,
        f"pair_style gran model hertz tangential history{keyword} rolling_friction cdt",
        "pair_coeff * *",
        f"bond_style parallel events {BREAKS_FILE}",
        moist,
        bond_coeff(b, plan.fidelity.bond_damping),
    ]


def _meshes(plan: RunPlan, inputs: DeckInputs) -> list[str]:
    geo = inputs.geometry
    axis = geo.rotor_axis
    p = axis.point
    v = plan.spec.forward_speed_m_s
    files = inputs.mesh_files
    swing = plan.spec.physics.swinging_flails.enabled
    wear = plan.spec.physics.blade_wear.enabled
    tag = []
    if swing:
        tag.append("swinging_flails on (flails trailed about their pins)")
    if wear:
        tag.append(f"blade_wear on (tips worn {g(plan.spec.physics.blade_wear.worn_length_mm)}"
                   " mm)")
    lines = [
        "# meshes (metres); the rotor records force and torque about its axis point",
        "# switch: " + ("; ".join(tag) if tag else "swinging_flails off; blade_wear off"),
        f"fix rotor all mesh/surface/stress file {files['rotor']} type 2 "
        f"reference_point {g(p[0])} {g(p[1])} {g(p[2])}",
        f"fix housing all mesh/surface file {files['housing']} type 2",
    ]
    meshes = ["rotor", "housing"]
    if "stationary_blades" in files:
        lines.append(f"fix stationary all mesh/surface file {files['stationary_blades']} type 2")
        meshes.append("stationary")
    # the field moves backwards under the machine: a conveyor at the forward speed
    lines.append(f"fix ground all mesh/surface file {files['ground']} type 3 "
                 f"surface_vel {g(-v)} 0 0")
    meshes.append("ground")
    if "side_walls" in files:
        lines.append(f"fix sides all mesh/surface file {files['side_walls']} type 2")
        meshes.append("sides")
    lines.append("fix walls all wall/gran model hertz tangential history rolling_friction cdt "
                 f"mesh n_meshes {len(meshes)} meshes {' '.join(meshes)}")
    d = axis.direction
    period = 60.0 / plan.spec.rotor_speed_rpm
    lines.append(f"fix spin all move/mesh mesh rotor rotate origin {g(p[0])} {g(p[1])} "
                 f"{g(p[2])} axis {g(d[0])} {g(d[1])} {g(d[2])} period {g(period)}")
    return lines


def _catch_walls(plan: RunPlan, box: SimulationBox) -> list[str]:
    """Plain walls on the box faces, so no straw is ever lost: a lost atom is then a fault."""
    lo, hi = box.lo, box.hi
    walls = [("xplane", lo[0]), ("xplane", hi[0]), ("zplane", lo[2]), ("zplane", hi[2])]
    if plan.geometry.ends != "periodic":
        walls += [("yplane", lo[1]), ("yplane", hi[1])]
    return ["# catch walls on the box faces (behind the landing strip, below the field, top)"] + [
        f"fix catch{i} all wall/gran model hertz tangential history rolling_friction cdt "
        f"primitive type 3 {kind} {g(pos)}"
        for i, (kind, pos) in enumerate(walls)
    ]


def _groups(plan: RunPlan) -> list[str]:
    lines = [
        ("# stems not yet released are not in the run: each batch is read in at its step"
         if plan.fidelity.feed_insertion == "staged" else
         "# parked stems are in no group but all: not integrated until released"),
        "group active initialize",
        "fix integr active nve/sphere",
        f"fix grav active gravity {g(GRAVITY)} vector 0 0 -1",
    ]
    return lines


def _air_drag(plan: RunPlan) -> list[str]:
    """switch air_drag: F = c |u - v| (u - v) per sphere, c = 1/2 rho Cd Do L; u = 0, or with
    a rotor inflow u = (0, 0, U) under the rotor (|x| < R, below the tip circle about the
    axis at x = 0, z = z_a), U = ratio x omega R. Our own fix (solver/dem/native/
    fix_air_drag.cpp): as atom-style variables the same force doubled a run's wall time."""
    drag = plan.spec.physics.air_drag
    if not drag.enabled:
        return ["# switch: air_drag off"]
    c = 0.5 * drag.air_density_kg_m3 * drag.drag_coefficient * plan.params.outer_diameter_m \
        * plan.chain.spacing
    if drag.rotor_inflow_ratio == 0.0:
        return [f"# switch: air_drag on (c = 1/2 rho Cd Do L = {g(c)} kg/m)",
                f"fix drag active air/drag {g(c)}"]
    r = plan.geometry.blade_tip_radius_m
    za = Layout(plan.geometry).axis_z
    u = drag.rotor_inflow_ratio * plan.omega_rad_s * r
    return [f"# switch: air_drag on (c = 1/2 rho Cd Do L = {g(c)} kg/m), air rising at "
            f"{g(u)} m/s under the rotor",
            f"fix drag active air/drag {g(c)} updraft {g(u)} {g(r)} 0 {g(za)}"]


def _ground(plan: RunPlan) -> list[str]:
    """switch straw_ground: its values are the ground's row of the material tables."""
    ground = plan.spec.physics.straw_ground
    if not ground.enabled:
        return ["# switch: straw_ground off: the ground is a smooth plane (type 3: no friction)"]
    return [f"# switch: straw_ground on: soil friction {g(ground.friction)}, rolling "
            f"{g(ground.rolling_friction)}, restitution {g(ground.restitution)} (type 3)"]


def rooting(plan: RunPlan, inputs: DeckInputs) -> list[str]:
    """Standing stubble: root spheres move with the field and feel no force until they have
    passed under the machine (then the stubble left standing is free)."""
    if not _rooted(plan):
        return ["# feed: stems not rooted"]
    x = inputs.geometry.outlet.plane_x_m
    return [
        "# feed: standing stubble rooted in the moving field",
        "group rootcand initialize",
        "group roots initialize",
        "group ahead initialize",
        "group behind initialize",
        "group freed initialize",
        f"region ahead_reg block {g(x)} INF INF INF INF INF units box",
        "fix anchor roots freeze",
    ]


def regroup_roots() -> list[str]:
    """Rebuild ``roots`` = rooted stems' root spheres that have never been behind the outlet
    plane (LIGGGHTS 3.8 groups only grow, so roots is rebuilt; ``freed`` only grows). A root
    once behind is freed for good: a blade can knock freed stubble forward again, and
    re-freezing it there would fix whatever velocity it had, e.g. down through the ground
    and out of the box (seen: a lost atom at 0.97 s of a 1.6 s bench run)."""
    return ["unfix anchor", "group roots delete", "group ahead delete",
            "group ahead region ahead_reg", "group behind delete",
            "group behind subtract all ahead", "group freed intersect rootcand behind",
            "group roots subtract rootcand freed", "fix anchor roots freeze"]


REMOVAL_REGION = "gone"


def removal_bounds(plan: RunPlan, outlet_x_m: float) -> tuple[float, float]:
    """(x, z): a sphere below both is taken out of the run (``discharged_straw: removed``).

    x is the outlet plane less one chain length and one contact radius, so every piece
    with a sphere there lies wholly behind the outlet plane: its centre has crossed it (R2
    has its discharge), whatever its shape. z is the height within which straw counts as
    landed (the geometry's ``landing_layer_m``): a thrown piece stays in the run until it
    has come down, so the breaks of its landing are in the events file as with the straw
    kept; straw fallen past the ground's end (below it) is taken out too."""
    x = outlet_x_m - plan.chain.length - plan.chain.contact_radius
    return x, plan.geometry.landing_layer_m


def removal_steps(plan: RunPlan) -> list[int]:
    """The steps at which landed straw behind the machine is deleted: dump steps (the dump
    at that step has been written when the ``run`` before the deletion ends, so every
    deleted sphere is in a frame first), about one release interval apart. Empty unless
    ``discharged_straw: removed``."""
    if plan.fidelity.discharged_straw != "removed":
        return []
    dump_every = plan.steps_for(plan.fidelity.dump_interval_s)
    every = dump_every * max(1, round(plan.fidelity.release_interval_s
                                      / plan.fidelity.dump_interval_s))
    return list(range(every, plan.steps, every))


def removal(plan: RunPlan, inputs: DeckInputs) -> list[str]:
    """The region whose spheres :func:`removal_steps` delete (none when straw is kept)."""
    if plan.fidelity.discharged_straw != "removed":
        return []  # kept: the deck as before the lever
    x, z = removal_bounds(plan, inputs.geometry.outlet.plane_x_m)
    return ["# discharged straw: deleted once landed a chain length behind the outlet plane",
            f"region {REMOVAL_REGION} block INF {g(x)} INF INF INF {g(z)} units box"]


def _rooted(plan: RunPlan) -> bool:
    return plan.spec.feed.rooted and plan.spec.feed.mode == "standing"


def _output(plan: RunPlan, inputs: DeckInputs) -> list[str]:
    d = inputs.geometry.rotor_axis.direction
    sample = plan.steps_for(plan.fidelity.sample_interval_s)
    dump_every = plan.steps_for(plan.fidelity.dump_interval_s)
    thermo = max(1, plan.steps // THERMO_LINES)
    check = plan.steps_for(TIMESTEP_CHECK_EVERY_S)
    # torque of the particles on the rotor about the axis; the motor supplies its opposite
    torque = (f"-(f_rotor[4]*({g(d[0])})+f_rotor[5]*({g(d[1])})+f_rotor[6]*({g(d[2])}))")
    return [
        "# output: torque the drive supplies M (N m), P = M omega (W), force on the rotor",
        f"variable t equal step*{g(plan.time_step_s)}",
        f"variable torque equal {torque}",
        f"variable power equal v_torque*{g(plan.omega_rad_s)}",
        "variable fx equal f_rotor[1]",
        "variable fy equal f_rotor[2]",
        "variable fz equal f_rotor[3]",
        f"fix tq all ave/time 1 {sample} {sample} v_t v_torque v_power v_fx v_fy v_fz "
        f"file {TORQUE_FILE}",
        "compute ke_t active ke",
        "compute ke_r active erotate/sphere",
        "compute bonds all bond/parallel",
        "variable spd atom sqrt(vx*vx+vy*vy+vz*vz)",
        "compute vmax active reduce max v_spd",
        f"fix en all ave/time {sample} 1 {sample} v_t c_ke_t c_ke_r c_bonds[1] c_bonds[2] "
        f"c_vmax file {ENERGY_FILE}",
        f"fix dtcheck all check/timestep/gran {check} 1.0 0.1",
        "thermo_style custom step atoms c_ke_t c_bonds[1] c_bonds[2] v_torque c_vmax",
        "thermo_modify norm no lost error",
        f"thermo {thermo}",
        f"dump traj active custom {dump_every} {DUMP_FILE} id mol x y z vx vy vz",
    ]


def _release(plan: RunPlan, feed: FeedPlan, inputs: DeckInputs) -> list[str]:
    """The release loop: one block per batch, a deletion of landed straw behind the machine
    at each of :func:`removal_steps` (none unless it is removed), then the rest of the
    run."""
    v = plan.spec.forward_speed_m_s
    rooted = _rooted(plan)
    staged = plan.fidelity.feed_insertion == "staged"
    lines = ["# release loop: " + ("read the batch in at its release pose" if staged
                                   else "park -> inlet") + ", field velocity, integrate"]
    done = 0
    # deletions and releases in step order; at one step the deletion first
    events: list[tuple[int, int, Batch | None]] = sorted(
        [(s, 0, None) for s in removal_steps(plan)]
        + [(b.step, 1, b) for b in feed.batches], key=lambda e: (e[0], e[1]))
    for step, _, event in events:
        if step > done:
            lines.append(f"run {step - done} pre yes post no")
            done = step
        if event is None:
            lines.append(f"delete_atoms region {REMOVAL_REGION}")
            continue
        batch = event
        ids = batch.straw_ids
        mol = f"{ids.start}:{ids.stop - 1}" if batch.count > 1 else f"{ids.start}"
        lines.append(f"# batch {batch.index}: stems {mol} at t = {g(batch.time_s)} s")
        if staged and batch.index > 0:
            lines += [f"read_data {batch_file(batch)} add",
                      f"group rel molecule {mol}"]
        elif staged and not first_parked(feed):
            lines.append(f"group rel molecule {mol}")  # in the first data file, in place
        else:
            lines += [f"group rel molecule {mol}",
                      f"displace_atoms rel move {g(-v * batch.time_s)} 0 {g(-feed.lift_m)} "
                      "units box"]
        lines += [
            f"velocity rel set {g(-v)} 0 0 units box",
            f"group active molecule {mol}",
        ]
        if rooted:
            roots = " ".join(str(atom_id(plan, s, 0)) for s in ids)
            lines += [f"group rootcand id {roots}"]
        lines.append("group rel delete")
        if rooted:
            lines += regroup_roots()
    if plan.steps > done:
        lines.append(f"run {plan.steps - done} pre yes post no")
    lines.append(f"write_dump active custom {FINAL_DUMP} id mol x y z vx vy vz")
    return lines


def _machine(plan: RunPlan, inputs: DeckInputs) -> list[list[str]]:
    """The sections every deck of a run shares: box, materials, contact and bond models,
    meshes, walls, integration, air drag. All physics switches live here or in the feed."""
    return [
        _header(plan, inputs.box),
        _materials(plan),
        _ground(plan),
        _contact(plan),
        _meshes(plan, inputs),
        _catch_walls(plan, inputs.box),
        _groups(plan),
        _air_drag(plan),
    ]


def render_deck(plan: RunPlan, feed: FeedPlan, inputs: DeckInputs) -> str:
    """The whole deck as text."""
    sections = [
        *_machine(plan, inputs),
        rooting(plan, inputs),
        removal(plan, inputs),
        _output(plan, inputs),
        _release(plan, feed, inputs),
    ]
    return "\n".join("\n".join(s) for s in sections if s) + "\n"


def render_probe_deck(plan: RunPlan, inputs: DeckInputs, body: list[str]) -> str:
    """The run's own machine and physics (the same rendered lines as its deck) without the
    feed, rooting or output, followed by ``body``.

    A switch whose effect drowns in a smoke run's chaos (two straws touching, one straw
    landing on the field) is shown on a probe: a handful of straws placed by the caller in
    the run's data file and watched under exactly the materials, contact and bond lines that
    switch writes into the real deck, so the probe cannot drift from what the device runs.
    """
    sections = [*_machine(plan, inputs), body]
    return "\n".join("\n".join(s) for s in sections) + "\n"
