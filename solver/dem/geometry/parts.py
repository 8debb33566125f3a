"""One trimesh per physical part, in machine coordinates (metres).

Parts are separate because LIGGGHTS treats them differently: the rotor is moved by
``fix move/mesh rotate`` and carries the torque sensor, everything else is fixed; the
ground may get a conveyor velocity (``surface_vel``) to stand in for the machine's travel.
Normals face where straw comes from: into the chamber for the housing, its lip, the
stationary blades' sides and the side plates, upwards for the ground, outwards for the
closed rotor and blade solids.
"""

from __future__ import annotations

import math

import trimesh

from solver.dem.geometry.layout import Layout
from solver.dem.geometry.shapes import (
    Point2,
    fan,
    grid_line,
    join,
    l_profile,
    plate,
    rectangle,
    rotor_frame,
    swept_strip,
)


def rotor_mesh(lay: Layout) -> trimesh.Trimesh:
    """The tube with every flail blade on it: one rigid body for ``fix move/mesh``."""
    p = lay.p
    parts = [_tube(lay)]
    for blade in lay.blades:
        profile = (l_profile(p.blade_thickness_m, lay.blade_root_m, lay.blade_outer_face_m,
                             p.l_foot_length_m)
                   if blade.foot_sign else
                   rectangle(-p.blade_thickness_m / 2.0, p.blade_thickness_m / 2.0,
                             lay.blade_root_m, lay.blade_outer_face_m))
        frame = rotor_frame(blade.angle_rad, blade.y_m, lay.axis_z)
        if blade.foot_sign < 0:
            # Half a turn about the blade's radial line: the foot points to -y, the plate
            # stays where it was, and the transform stays a proper rotation.
            frame = frame @ trimesh.transformations.rotation_matrix(math.pi, (0.0, 1.0, 0.0))
        fan_from = len(profile) - 1
        parts.append(plate(profile, fan_from, p.blade_width_m, frame))
    return join(parts)


def _tube(lay: Layout) -> trimesh.Trimesh:
    p = lay.p
    n = p.shaft_sections
    # Clockwise in x-z, so the swept mantle faces outwards (see shapes.swept_strip).
    ring: list[Point2] = [lay.on_arc(-2.0 * math.pi * k / n, p.shaft_radius_m)
                          for k in range(n + 1)]
    mantle = swept_strip(ring, lay.y_stations)
    centre = (0.0, lay.axis_z)
    caps = [fan(centre, ring[:-1], 0.0, -1.0), fan(centre, ring[:-1], p.width_m, 1.0)]
    return join([mantle, *caps])


def housing_mesh(lay: Layout) -> trimesh.Trimesh:
    """The faceted arc and the front lip down to the inlet, one surface facing the rotor."""
    p = lay.p
    front_x, front_z = lay.front_edge
    arc = [lay.on_arc(a, lay.housing_vertex_radius_m) for a in lay.arc_angles_rad]
    lip: list[Point2] = []
    if front_z - p.inlet_height_m > 1e-9:
        # Upwards, so the lip faces backwards into the chamber; cut like the strips.
        zs = grid_line(p.inlet_height_m, front_z, p.mesh_cell_m)
        lip = [(front_x, z) for z in zs[:-1]]
    return swept_strip(lip + arc, lay.y_stations)


def stationary_mesh(lay: Layout) -> trimesh.Trimesh | None:
    """Stationary blades standing in from the housing; ``None`` when there are none."""
    p = lay.p
    if not lay.stationary_blades:
        return None
    span = lay.stationary_outer_m - lay.stationary_inner_m
    centre_r = (lay.stationary_outer_m + lay.stationary_inner_m) / 2.0
    boxes = []
    for s in lay.stationary_blades:
        frame = rotor_frame(s.angle_rad, s.y_m, lay.axis_z)
        shift = trimesh.transformations.translation_matrix((0.0, centre_r, 0.0))
        extents = (s.thickness_m, span, p.stationary_blade_width_m)
        boxes.append(trimesh.creation.box(extents=extents, transform=frame @ shift))
    return join(boxes)


def ground_mesh(lay: Layout, x_lo: float, x_hi: float) -> trimesh.Trimesh:
    """The field under the machine and the landing strip behind it, facing up."""
    xs = grid_line(x_lo, x_hi, lay.p.mesh_cell_m)
    return swept_strip([(x, 0.0) for x in xs], lay.y_stations)


def side_walls_mesh(lay: Layout) -> trimesh.Trimesh | None:
    """Side plates closing the chamber at both slice ends (``ends = "walls"`` only).

    The plate is the chamber's cross-section: under the housing arc, down to the ground
    between the front lip and the rear edge. It is star-shaped about the rotor axis, so a
    fan from the axis triangulates it.
    """
    if lay.p.ends != "walls":
        return None
    arc = [lay.on_arc(a, lay.housing_vertex_radius_m) for a in lay.arc_angles_rad]
    rear_x, _ = lay.rear_edge
    front_x, _ = lay.front_edge
    ring = [*arc, (rear_x, 0.0), (front_x, 0.0)]
    centre = (0.0, lay.axis_z)
    return join([fan(centre, ring, 0.0, 1.0),
                                     fan(centre, ring, lay.p.width_m, -1.0)])
