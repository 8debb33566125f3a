"""Build the device: STL files for every part plus the regions and summary a run needs.

This is the one entry point the deck writer calls. It returns everything the deck template
must not recompute (rotor axis and sense, domain box, inlet, outlet, sampling areas), so the
deck can stay a template and the geometry stays the single source of truth.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import numpy as np
import trimesh
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict

from solver.dem.geometry.layout import Layout, layout_of
from solver.dem.geometry.params import ChopperGeometry
from solver.dem.geometry.parts import (
    ground_mesh,
    housing_mesh,
    rotor_mesh,
    side_walls_mesh,
    stationary_mesh,
)
from solver.dem.geometry.regions import (
    Box,
    OutletRegion,
    Vec3,
    domain_box,
    ground_extent,
    inlet_box,
    landing_box,
    outlet_region,
    sampling_areas,
    width_strips,
)
from solver.dem.geometry.stl import smallest_angle_deg, write_ascii_stl

PartName = Literal["rotor", "housing", "stationary_blades", "ground", "side_walls"]
Material = Literal["steel", "soil"]

SummaryValue = float | int | str | bool


class MeshPart(BaseModel):
    """One STL file and how a deck should use it."""

    model_config = ConfigDict(frozen=True)

    name: PartName
    path: Path
    moving: bool
    """True only for the rotor (``fix move/mesh rotate``)."""
    material: Material
    triangles: int
    smallest_angle_deg: float


class RotorAxis(BaseModel):
    """Rotation axis; positive right-handed rotation about ``direction`` is the working sense."""

    model_config = ConfigDict(frozen=True)

    point: Vec3
    direction: Vec3


class GeometryFiles(BaseModel):
    """What :func:`build_geometry` wrote and where everything is (metres)."""

    model_config = ConfigDict(frozen=True)

    parts: tuple[MeshPart, ...]
    rotor_axis: RotorAxis
    domain: Box
    periodic_y: bool
    inlet: Box
    outlet: OutletRegion
    landing: Box
    sampling_areas: tuple[Box, ...]
    width_strips: tuple[Box, ...]
    summary: dict[str, SummaryValue]

    def part(self, name: PartName) -> MeshPart | None:
        return next((p for p in self.parts if p.name == name), None)

    @property
    def rotor(self) -> Path:
        """The rotor's STL (always built), for ``fix move/mesh``."""
        return next(p.path for p in self.parts if p.name == "rotor")


def geometry_summary(params: ChopperGeometry) -> dict[str, SummaryValue]:
    """The device in a few numbers for ``result.json`` (no files written)."""
    lay = layout_of(params)
    front_x, front_z = lay.front_edge
    rear_x, rear_z = lay.rear_edge
    kinds = [b.kind for b in lay.blades]
    summary: dict[str, SummaryValue] = {
        "width_m": params.width_m,
        "ends": params.ends,
        "rotor_sense": params.rotor_sense,
        "axis_height_m": lay.axis_z,
        "shaft_radius_m": params.shaft_radius_m,
        "blade_tip_radius_m": params.blade_tip_radius_m,
        "pin_radius_m": lay.pin_radius_m,
        "housing_inner_radius_m": lay.housing_radius_m,
        "clearance_m": params.clearance_m,
        "blade_rows": lay.rows,
        "blades_per_row": lay.blades_per_row,
        "blades_total": len(lay.blades),
        "straight_blades": kinds.count("straight"),
        "l_blades": kinds.count("l_shaped"),
        "helix_step_deg": params.helix_step_deg,
        "helix_periodic": _helix_closes(params, lay),
        "stationary_blades": len(lay.stationary_blades),
        "stationary_layout": "between_rows" if lay.stationary_between_rows else "in_line",
        "stationary_gap_m": (lay.stationary_inner_m - params.blade_tip_radius_m
                             if lay.stationary_blades else params.clearance_m),
        "housing_front_deg": params.housing_front_deg,
        "housing_rear_deg": params.housing_rear_deg,
        "inlet_height_m": params.inlet_height_m,
        "front_opening_m": front_z,
        "outlet_height_m": rear_z,
        "outlet_plane_x_m": rear_x,
        "front_lip_x_m": front_x,
        "tip_ground_gap_m": params.tip_ground_gap_m,
        "stubble_height_m": params.stubble_height_m,
    }
    if lay.stationary_side_gap_m is not None:
        summary["stationary_side_gap_m"] = lay.stationary_side_gap_m
    return summary


def _helix_closes(params: ChopperGeometry, lay: Layout) -> bool:
    """Whether the slice's last row leads into its first, so a periodic slice is seamless."""
    spacing = 360.0 / lay.blades_per_row
    turn = (lay.rows * params.helix_step_deg) % spacing
    return math.isclose(turn, 0.0, abs_tol=1e-6) or math.isclose(turn, spacing, abs_tol=1e-6)


def build_geometry(params: ChopperGeometry, out_dir: Path | str) -> GeometryFiles:
    """Write one ASCII STL per part into ``out_dir`` and describe the device around them."""
    out = Path(out_dir)
    lay = layout_of(params)
    x_lo, x_hi = ground_extent(lay)
    meshes: dict[PartName, tuple[trimesh.Trimesh | None, bool, Material]] = {
        "rotor": (rotor_mesh(lay), True, "steel"),
        "housing": (housing_mesh(lay), False, "steel"),
        "stationary_blades": (stationary_mesh(lay), False, "steel"),
        "ground": (ground_mesh(lay, x_lo, x_hi), False, "soil"),
        "side_walls": (side_walls_mesh(lay), False, "steel"),
    }
    parts: list[MeshPart] = []
    bounds: list[NDArray[np.float64]] = []
    for name, (mesh, moving, material) in meshes.items():
        if mesh is None:
            continue
        path = write_ascii_stl(mesh, out / f"{name}.stl", name)
        bounds.append(mesh.bounds)
        parts.append(MeshPart(name=name, path=path, moving=moving, material=material,
                              triangles=len(mesh.faces),
                              smallest_angle_deg=smallest_angle_deg(mesh)))
    inlet = inlet_box(lay)
    bounds.append(_box_bounds(inlet))
    domain = domain_box(lay, bounds)
    return GeometryFiles(
        parts=tuple(parts),
        rotor_axis=RotorAxis(point=(0.0, 0.0, lay.axis_z), direction=lay.axis_direction),
        domain=domain,
        periodic_y=params.ends == "periodic",
        inlet=inlet,
        outlet=outlet_region(lay, domain),
        landing=landing_box(lay),
        sampling_areas=sampling_areas(lay),
        width_strips=width_strips(lay),
        summary=geometry_summary(params),
    )


def _box_bounds(box: Box) -> NDArray[np.float64]:
    return np.array([box.lo, box.hi], dtype=float)
