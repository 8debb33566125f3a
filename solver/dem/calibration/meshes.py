"""Fixture meshes (ASCII STL): cylinders for supports and indenter, a flat-edged blade.

Cylinders are prisms along y with a flat facet facing the straw, so that a sphere resting on
one touches a face with its normal along z (not an edge, whose contact normal would push the
straw sideways along x). The bending supports are grooved: a V-groove runs round the
cylinder at y = 0 (a grooved roller, like a sheave), so a straw lying across it sits in the
groove and is centred in y by the two flanks.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import trimesh

from solver.dem.geometry.stl import write_ascii_stl

SIDES = 48


def y_cylinder(centre_x: float, centre_z: float, radius: float, width: float,
               flat_up: bool) -> trimesh.Trimesh:
    """A closed prism of ``SIDES`` sides, axis along y, with a facet at the top (or bottom)."""
    step = 2.0 * math.pi / SIDES
    # vertices at angles offset by half a step from +z (or -z): a face is centred there
    start = (math.pi / 2.0 if flat_up else -math.pi / 2.0) + step / 2.0
    ring = [(centre_x + radius * math.cos(start + k * step),
             centre_z + radius * math.sin(start + k * step)) for k in range(SIDES)]
    return _extrude(ring, width)


def grooved_y_cylinder(centre_x: float, centre_z: float, radius: float, groove_depth: float,
                       groove_half_width: float, width: float) -> trimesh.Trimesh:
    """A ``SIDES``-sided cylinder along y whose bottom-of-groove radius is ``radius``, with a
    symmetric V-groove round it at y = 0: outside ``|y| > groove_half_width`` the radius is
    ``radius + groove_depth``; flanks at atan(depth / half-width) to the axis. A facet of
    every ring faces +z (the straw rests on faces, not edges)."""
    if not 0.0 < groove_half_width < width / 2.0 or groove_depth <= 0.0:
        raise ValueError("the groove must be narrower than the cylinder and have a depth")
    step = 2.0 * math.pi / SIDES
    start = math.pi / 2.0 + step / 2.0
    outer = radius + groove_depth
    stations = [(-width / 2.0, outer), (-groove_half_width, outer), (0.0, radius),
                (groove_half_width, outer), (width / 2.0, outer)]
    verts: list[tuple[float, float, float]] = []
    for y, rho in stations:
        verts += [(centre_x + rho * math.cos(start + k * step), y,
                   centre_z + rho * math.sin(start + k * step)) for k in range(SIDES)]
    faces: list[tuple[int, int, int]] = []
    for j in range(len(stations) - 1):
        a0, b0 = j * SIDES, (j + 1) * SIDES
        for k in range(SIDES):
            k1 = (k + 1) % SIDES
            faces += [(a0 + k, a0 + k1, b0 + k1), (a0 + k, b0 + k1, b0 + k)]
    last = (len(stations) - 1) * SIDES
    for k in range(1, SIDES - 1):  # end caps (fans)
        faces += [(0, k + 1, k), (last, last + k, last + k + 1)]
    mesh = trimesh.Trimesh(vertices=np.array(verts), faces=np.array(faces), process=True)
    trimesh.repair.fix_normals(mesh)
    return mesh


def blade(centre_x: float, bottom_z: float, thickness: float, height: float,
          width: float) -> trimesh.Trimesh:
    """A rectangular blade of ``thickness`` (x) with its flat cutting edge at ``bottom_z``."""
    h = thickness / 2.0
    ring = [(centre_x - h, bottom_z), (centre_x + h, bottom_z),
            (centre_x + h, bottom_z + height), (centre_x - h, bottom_z + height)]
    return _extrude(ring, width)


def _extrude(ring: list[tuple[float, float]], width: float) -> trimesh.Trimesh:
    """Extrude a convex x-z polygon (counter-clockwise seen from +y... either way) along y."""
    n = len(ring)
    verts = [(x, -width / 2.0, z) for x, z in ring] + [(x, width / 2.0, z) for x, z in ring]
    faces: list[tuple[int, int, int]] = []
    for k in range(n):
        a, b = k, (k + 1) % n
        faces += [(a, b, n + b), (a, n + b, n + a)]
    for k in range(1, n - 1):
        faces += [(0, k + 1, k), (n, n + k, n + k + 1)]
    mesh = trimesh.Trimesh(vertices=np.array(verts), faces=np.array(faces), process=True)
    trimesh.repair.fix_normals(mesh)
    return mesh


def write(mesh: trimesh.Trimesh, path: Path, name: str) -> str:
    """Write and return the file name the deck uses (relative to the run directory)."""
    write_ascii_stl(mesh, path, name)
    return path.name
