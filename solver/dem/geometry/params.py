"""The chopper's dimensions as one validated parameter set.

Every length is in metres and every angle in degrees, and the unit is part of each field
name (``clearance_m``, ``housing_rear_deg``) so a study file or a ``result.json`` can never
be read in the wrong unit. The study states its clearance factor C in centimetres; the run
specification converts once, at its edge, and this model never sees centimetres.

Defaults are *our* reading of a 2.4 m tractor-mounted flail stubble chopper of the study's
kind (the paper gives no drawing): see ``docs/device-geometry.md`` for where each comes from.

Validation happens twice, deliberately: per-field ranges (pydantic) catch typos and signs;
the cross-field checks in :mod:`solver.dem.geometry.checks` catch machines that cannot be
built (blades through the housing, blades through each other, an inlet taller than the
opening). Both end as :class:`~solver.errors.InputError` naming the parameter, before any
mesh is written or LIGGGHTS is started.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal, Self

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from solver.errors import InputError
from solver.study.load import validation_error_to_input_error

Ends = Literal["periodic", "walls"]
RotorSense = Literal["up_cut", "down_cut"]


def _length(default: float, doc: str, *, gt: float = 0.0, le: float = 10.0) -> Any:
    return Field(default=default, gt=gt, le=le, description=f"{doc} [m]",
                 json_schema_extra={"unit": "m"})


def _angle(default: float, doc: str, *, ge: float, le: float) -> Any:
    return Field(default=default, ge=ge, le=le, description=f"{doc} [deg]",
                 json_schema_extra={"unit": "deg"})


def _count(default: int, doc: str, *, ge: int, le: int) -> Any:
    return Field(default=default, ge=ge, le=le, description=f"{doc} [-]",
                 json_schema_extra={"unit": "-"})


class ChopperGeometry(BaseModel):
    """Dimensions of the stubble chopper and of the simulated slice of it.

    Frame: x points forward (direction of travel), y along the rotor axis from one end of the
    simulated slice (y = 0) to the other (y = width_m), z up; the ground is z = 0. Angles
    around the rotor are measured in the x-z plane from +x (front) towards +z (top), so the
    front is 0 deg, the top 90 deg and the rear 180 deg.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    # --- rotor and slice ---------------------------------------------------------------
    rotor_length_m: float = _length(2.4, "working width of the whole machine (study: 2.4 m)")
    width_m: float = _length(
        0.2, "simulated slice of the rotor along its axis; up to rotor_length_m (full width)"
    )
    shaft_radius_m: float = _length(0.08, "outer radius of the rotor tube", le=1.0)
    blade_tip_radius_m: float = _length(
        0.25, "radius of the circle swept by the farthest point of every flail blade (R_tip)",
        le=2.0,
    )
    blade_length_m: float = _length(
        0.13, "free flail length from its pin to the tip; a lug holds the pin on the tube",
        le=2.0,
    )
    blade_width_m: float = _length(0.05, "blade width, in the direction of rotation", le=0.5)
    blade_thickness_m: float = _length(0.008, "blade plate thickness, along the axis", le=0.1)
    l_foot_length_m: float = Field(
        default=0.04, ge=0.0, le=0.5,
        description="axial length of the bent foot of an L-shaped blade, from the shank's "
        "face [m]", json_schema_extra={"unit": "m"},
    )
    row_pitch_m: float = _length(
        0.1, "axial distance between blade rows; width_m must be a whole number of pitches",
        le=2.0,
    )
    straight_blades_per_row: int = _count(1, "straight blades in each row", ge=0, le=24)
    l_blades_per_row: int = _count(2, "L-shaped blades in each row", ge=0, le=24)
    helix_step_deg: float = _angle(
        60.0, "phase advance of each row over the previous one (the helix)", ge=-360.0, le=360.0
    )
    helix_start_deg: float = _angle(
        0.0, "angle of the first blade of the first row at time zero", ge=-360.0, le=360.0
    )
    rotor_sense: RotorSense = Field(
        default="up_cut",
        description="up_cut: blades rise at the front and carry straw over the top to the "
        "rear outlet; down_cut: the reverse",
    )

    # --- housing -----------------------------------------------------------------------
    clearance_m: float = _length(
        0.10, "gap between the blade-tip circle and the housing wall (factor C; the study "
        "tried 0.06-0.14 m and designed 0.08-0.12 m)", le=0.5,
    )
    housing_front_deg: float = _angle(
        0.0, "angle of the housing's front edge (at or below the axis)", ge=-90.0, le=0.0
    )
    housing_rear_deg: float = _angle(
        200.0, "angle of the housing's rear edge, above the outlet", ge=180.0, le=270.0
    )
    facet_angle_deg: float = Field(
        default=3.0, gt=0.5, le=15.0,
        description="largest angle spanned by one facet of the faceted housing arc and shaft "
        "[deg]", json_schema_extra={"unit": "deg"},
    )
    stationary_blade_angles_deg: tuple[float, ...] = Field(
        default=(60.0,),
        description="angular positions of the stationary-blade rows on the housing; each row "
        "has one stationary blade in line with every flail row; empty for none [deg]",
        json_schema_extra={"unit": "deg"},
    )
    stationary_blade_height_m: float = _length(
        0.04, "how far a stationary blade in line with the rows (stationary_blade_reach_m "
        "None) stands in from the housing wall", le=0.5
    )
    stationary_blade_reach_m: float | None = Field(
        default=0.04, ge=-0.5, le=0.5,
        description="a length: the stationary blades are counter-knives standing between the "
        "flail rows (and across a periodic seam), their inner edge this far inside the "
        "blade-tip circle whatever the clearance, so each flail passes beside one with a "
        "side gap a stem cannot slip through. None: they stand in line with the flail rows, "
        "stationary_blade_height_m in from the wall and short of the tips [m]",
        json_schema_extra={"unit": "m"},
    )
    stationary_blade_width_m: float = _length(
        0.04, "stationary blade width along the housing, in the direction of rotation", le=0.5
    )
    stationary_blade_thickness_m: float = _length(
        0.006, "stationary blade plate thickness, along the axis", le=0.1
    )

    # --- field, inlet, outlet ----------------------------------------------------------
    tip_ground_gap_m: float = _length(
        0.05, "height of the lowest point of the blade-tip circle above the ground", le=1.0
    )
    stubble_height_m: float = _length(
        0.20, "height of the standing stubble / straw layer in front (study: 200 mm)", le=2.0
    )
    inlet_height_m: float = _length(
        0.22, "height of the inlet gap between the ground and the housing's front lip", le=2.0
    )
    inlet_start_m: float = _length(
        0.45, "distance ahead of the rotor axis where the straw-insertion box begins; fixed, "
        "so the field does not move when a study varies the clearance", le=5.0,
    )
    inlet_length_m: float = _length(
        0.30, "length, along the travel direction, of the box in front of the inlet where "
        "straw is inserted", le=5.0,
    )
    landing_start_m: float = _length(
        0.45, "distance behind the rotor axis where the landing strip begins; fixed for the "
        "same reason (sampling areas must not move with a factor)", le=5.0,
    )
    landing_length_m: float = _length(
        1.0, "length of the ground strip behind the outlet where thrown straw lands", le=20.0
    )
    landing_layer_m: float = _length(
        0.03, "height above the ground within which straw counts as landed", le=1.0
    )
    sampling_areas: int = _count(
        5, "equal sampling areas along the pass in the landing strip (study: 5)", ge=2, le=50
    )
    width_sampling_areas: int = _count(
        5, "equal sampling strips across the width of the landing strip", ge=1, le=50
    )
    ends: Ends = Field(
        default="periodic",
        description="periodic: the slice repeats along the axis (LIGGGHTS 'p' in y); walls: "
        "side plates close the chamber at y = 0 and y = width_m",
    )

    # --- meshing -----------------------------------------------------------------------
    shaft_sections: int = _count(32, "facets around the rotor tube", ge=8, le=256)
    mesh_cell_m: float = _length(
        0.05, "largest panel edge of flat and swept surfaces (LIGGGHTS warns about slivers)",
        le=1.0,
    )
    domain_margin_m: float = _length(
        0.02, "space between the outermost mesh and the simulation box", le=1.0
    )

    @model_validator(mode="after")
    def _buildable(self) -> Self:
        # Imported here: checks needs the layout, which needs this class.
        from solver.dem.geometry.checks import check_geometry

        check_geometry(self)
        return self


def parse_geometry(data: Mapping[str, Any], *, field_prefix: str = "") -> ChopperGeometry:
    """Validate a mapping (study file, API body); every problem is one :class:`InputError`.

    ``field_prefix`` (e.g. ``"geometry"``) is put in front of the field name so the error
    points at the place in the user's document.
    """
    if not isinstance(data, Mapping):
        raise InputError("the geometry must be a mapping of parameter names to values",
                         field=field_prefix or "geometry")
    try:
        return ChopperGeometry.model_validate(dict(data))
    except ValidationError as err:
        problem = validation_error_to_input_error(err)
    except InputError as err:
        problem = err
    if field_prefix:
        problem.field = f"{field_prefix}.{problem.field}" if problem.field else field_prefix
    raise problem from None
