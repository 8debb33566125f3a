"""Material and contact parameters of the straw model, validated once at the edge.

Every number the DEM decks use comes from one :class:`DemParameters`. Its field names and
units are exactly those of the study's table (``examples/reference_dem_parameters.csv``) so a
user can copy a row into a ``--params`` file without translating anything, and its defaults
are the study's values, so a params file only has to name what it changes. Lengths stay in
millimetres as the table gives them; the ``*_m`` properties are the only way the physics
modules read them, which keeps unit conversion in one place.

Validation is strict (unknown keys, wrong units, non-physical values are :class:`InputError`
naming the parameter) because a silently accepted typo costs a night of simulation.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Self

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from solver.errors import InputError
from solver.study.load import validation_error_to_input_error
from solver.textfiles import csv_table, read_text

MM = 1e-3
"""Metres per millimetre."""
MODEL_FIELDS = ("straw_kink_factor", "straw_kink_residual", "straw_kink_tear_rotation",
                "bond_contact_range_factor")
"""Fields of ours that the study's table does not have (each with a default that is our model's
reading of the study, documented where it is used); every other field is a row of the table."""


def _param(
    default: float,
    unit: str,
    doc: str,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
) -> Any:
    """A field carrying its unit, so the CSV loader can refuse a row written in other units."""
    return Field(default=default, description=f"{doc} [{unit}]", json_schema_extra={"unit": unit},
                 gt=gt, ge=ge, lt=lt, le=le)


def _positive(default: float, unit: str, doc: str) -> Any:
    return _param(default, unit, doc, gt=0.0)


def _non_negative(default: float, unit: str, doc: str) -> Any:
    return _param(default, unit, doc, ge=0.0)


def _poisson(default: float, doc: str) -> Any:
    # Thermodynamic stability of an isotropic solid needs -1 < nu < 0.5; 0.5 itself
    # (incompressible) makes E* finite but the Rayleigh and Hertz formulas meaningless.
    return _param(default, "-", doc, gt=-1.0, lt=0.5)


def _restitution(default: float, doc: str) -> Any:
    # 0 would need infinite damping in the Hertz-Mindlin damping law; > 1 creates energy.
    return _param(default, "-", doc, gt=0.0, le=1.0)


class DemParameters(BaseModel):
    """All material, contact, bond, geometry and process parameters of the study's table."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    # --- straw and blade materials (contact moduli; see docs/straw-model.md) ---
    straw_density: float = _positive(240.0, "kg/m3", "density of the straw wall material")
    straw_poisson_ratio: float = _poisson(0.4, "Poisson ratio of straw (contact)")
    straw_shear_modulus: float = _positive(1.0e6, "Pa", "shear modulus of straw (contact)")
    blade_density: float = _positive(7865.0, "kg/m3", "density of the blade steel")
    blade_poisson_ratio: float = _poisson(0.3, "Poisson ratio of the blade steel")
    blade_shear_modulus: float = _positive(7.9e10, "Pa", "shear modulus of the blade steel")
    # --- contact pairs ---
    restitution_straw_blade: float = _restitution(0.3, "coefficient of restitution straw-blade")
    static_friction_straw_blade: float = _non_negative(0.42, "-", "static friction straw-blade")
    rolling_friction_straw_blade: float = _non_negative(0.01, "-",
                                                        "rolling friction straw-blade")
    restitution_straw_straw: float = _restitution(0.28, "coefficient of restitution straw-straw")
    static_friction_straw_straw: float = _non_negative(0.54, "-", "static friction straw-straw")
    rolling_friction_straw_straw: float = _non_negative(0.05, "-",
                                                        "rolling friction straw-straw")
    # --- parallel bond (EDEM Bonding V2 as the study writes it) ---
    bond_normal_stiffness_per_area: float = _positive(
        7.6e8, "N/m3", "bond normal stiffness per bond area, kn (axial spring = kn * A_b)")
    bond_tangential_stiffness_per_area: float = _positive(
        6.8e8, "N/m3", "bond shear stiffness per bond area, kt")
    bond_normal_strength: float = _positive(7.7e6, "Pa", "bond tensile strength sigma_max")
    bond_tangential_strength: float = _positive(7.2e6, "Pa", "bond shear strength tau_max")
    jkr_surface_energy_straw_straw: float = _non_negative(
        0.55, "J/m2", "JKR surface energy gamma between wet straws (pull-off 1.5 pi gamma R*)")
    bonded_disk_scale: float = _positive(
        1.1, "-", "bond radius R_B = scale * geometric radius of the smaller sphere")
    sphere_geometric_radius: float = _positive(0.55, "mm", "physical radius of a straw sphere")
    sphere_contact_radius: float = _positive(
        0.65, "mm", "radius used for contact detection (>= geometric radius)")
    bond_normal_range: float = _non_negative(
        5.3e7, "N/m3", "half-width of the uniform random spread of kn between bonds")
    bond_shear_range: float = _non_negative(
        4.7e7, "N/m3", "half-width of the uniform random spread of kt between bonds")
    bond_contact_range_factor: float = _positive(
        1.0, "-", "stretch and slip at which a bond is lost / those at which its pair's "
        "contact spheres stop overlapping (1, the default: EDEM's loss of contact, our "
        "reading of the study; solver/dem/straw.py ContactRange): where that loss governs, "
        "as it does for the study's table, the bonds' break strength is proportional to "
        "it; ours, not the study's")
    straw_kink_factor: float = _non_negative(
        0.0, "-", "kink moment of the straw / Brazier's moment of its tube (0, the default: "
        "the study's straw, which never kinks; 1: Brazier's); ours, not the study's")
    straw_kink_residual: float = _param(
        1.0, "-", "moment a kinked straw still carries when its wall tears / its kink moment "
        "(1, the default: a plateau; below 1 the kink softens linearly with the hinge's "
        "rotation); ours, not the study's", ge=0.0, le=1.0)
    straw_kink_tear_rotation: float = _non_negative(
        0.0, "rad", "hinge rotation past the kink at which the kinked wall tears, e.g. a "
        "measured fold angle (0, the default: where the ring tube would have broken, "
        "(M_f - M_k) L / EI); ours, not the study's")
    # --- straw geometry as modelled ---
    straw_outer_diameter: float = _positive(6.6, "mm", "outer diameter of the straw tube")
    straw_inner_diameter: float = _non_negative(5.5, "mm",
                                                "inner diameter of the straw tube")
    straw_wall_thickness: float = _positive(
        1.1, "mm", "wall thickness as the study states it (not (Do - Di)/2 there: see notes)")
    straw_model_length: float = _positive(200.2, "mm", "length of one modelled straw")
    # --- straw as measured (reported, not used by the chain) ---
    measured_outer_diameter_mean: float = _positive(6.6, "mm", "measured mean outer diameter")
    measured_inner_diameter_mean: float = _non_negative(4.52, "mm",
                                                        "measured mean inner diameter")
    measured_wall_thickness_mean: float = _positive(1.05, "mm", "measured mean wall thickness")
    straw_moisture_content_mean: float = _param(62.45, "%", "moisture content, wet basis",
                                                ge=0.0, lt=100.0)
    straw_moisture_content_sd: float = _non_negative(3.73, "%", "moisture content, std dev")
    # --- field and process ---
    stubble_height: float = _positive(200.0, "mm", "stubble height left standing")
    straw_coverage_mass: float = _positive(2.2, "kg/m2", "straw mass per field area")
    straw_stem_density: float = _positive(300.0, "stems/m2", "stems per field area")
    straw_generation_rate: float = _positive(360.0, "stems/s", "straws inserted per second")
    time_step: float = _positive(2.0e-6, "s", "integration time step the study used")
    simulated_time: float = _positive(2.0, "s", "simulated time per run")
    prototype_working_width: float = _positive(2.4, "m", "working width of the prototype")

    @model_validator(mode="after")
    def _geometry(self) -> Self:
        # Raised as ValueError with the field name first so the InputError names it.
        if self.straw_inner_diameter >= self.straw_outer_diameter:
            raise _FieldProblem(
                "straw_inner_diameter",
                f"inner diameter {self.straw_inner_diameter} mm must be smaller than the "
                f"outer diameter {self.straw_outer_diameter} mm",
            )
        if self.sphere_contact_radius < self.sphere_geometric_radius:
            raise _FieldProblem(
                "sphere_contact_radius",
                f"contact radius {self.sphere_contact_radius} mm is smaller than the "
                f"geometric radius {self.sphere_geometric_radius} mm",
            )
        if 2.0 * self.sphere_geometric_radius > self.straw_outer_diameter:
            raise _FieldProblem(
                "sphere_geometric_radius",
                f"a sphere of diameter {2 * self.sphere_geometric_radius:.4g} mm is larger "
                f"than the straw ({self.straw_outer_diameter} mm)",
            )
        if self.bond_normal_range >= self.bond_normal_stiffness_per_area:
            raise _FieldProblem("bond_normal_range",
                                "the random spread would make some bond stiffnesses <= 0")
        if self.bond_shear_range >= self.bond_tangential_stiffness_per_area:
            raise _FieldProblem("bond_shear_range",
                                "the random spread would make some bond stiffnesses <= 0")
        return self

    def consistency_notes(self) -> list[str]:
        """Disagreements inside the table that are not errors (the study's own table has one).

        The study gives Do 6.6, Di 5.5 and wall 1.1 mm, but (6.6 - 5.5)/2 = 0.55. 5.5 mm is
        Do - 2 r_geo, the circle through the centres of 1.1 mm spheres filling a 1.1 mm wall,
        so the table most likely mixes the tube's envelope with its sphere-centre circle.
        Refusing the reference table would help nobody; saying so is the honest option.
        """
        notes: list[str] = []
        wall = (self.straw_outer_diameter - self.straw_inner_diameter) / 2.0
        if not math.isclose(wall, self.straw_wall_thickness, rel_tol=0.02):
            notes.append(
                f"straw_wall_thickness {self.straw_wall_thickness:g} mm disagrees with "
                f"(outer - inner)/2 = {wall:.4g} mm; the tube formulas use the diameters"
            )
        centre_circle = self.straw_outer_diameter - 2.0 * self.sphere_geometric_radius
        if math.isclose(centre_circle, self.straw_inner_diameter, rel_tol=1e-3):
            notes.append(
                f"straw_inner_diameter {self.straw_inner_diameter:g} mm equals outer diameter "
                "- 2 x geometric radius: it is the circle of sphere centres of a ring tube, "
                "not the bore of the straw"
            )
        return notes

    # --- SI views used by the physics modules ---
    @property
    def straw_youngs_modulus(self) -> float:
        """Young's modulus of straw from G and nu, Pa (the table gives G, engines want E)."""
        return youngs_modulus(self.straw_shear_modulus, self.straw_poisson_ratio)

    @property
    def blade_youngs_modulus(self) -> float:
        """Young's modulus of the blade steel, Pa."""
        return youngs_modulus(self.blade_shear_modulus, self.blade_poisson_ratio)

    @property
    def outer_diameter_m(self) -> float:
        return self.straw_outer_diameter * MM

    @property
    def inner_diameter_m(self) -> float:
        return self.straw_inner_diameter * MM

    @property
    def length_m(self) -> float:
        return self.straw_model_length * MM

    @property
    def geometric_radius_m(self) -> float:
        return self.sphere_geometric_radius * MM

    @property
    def contact_radius_m(self) -> float:
        return self.sphere_contact_radius * MM

    @property
    def bond_radius_m(self) -> float:
        """R_B = disk scale x geometric radius (EDEM Bonding V2: of the smaller sphere)."""
        return self.bonded_disk_scale * self.sphere_geometric_radius * MM


class _FieldProblem(ValueError):
    """A cross-field problem that knows which parameter is to blame."""

    def __init__(self, field: str, reason: str):
        super().__init__(reason)
        self.field = field
        self.reason = reason


def youngs_modulus(shear_modulus: float, poisson_ratio: float) -> float:
    """E = 2 G (1 + nu), isotropic elasticity."""
    return 2.0 * shear_modulus * (1.0 + poisson_ratio)


def effective_modulus(e1: float, nu1: float, e2: float, nu2: float) -> float:
    """Hertz E* = 1 / ((1 - nu1^2)/E1 + (1 - nu2^2)/E2), as LIGGGHTS' hertz model uses."""
    return 1.0 / ((1.0 - nu1**2) / e1 + (1.0 - nu2**2) / e2)


def effective_radius(r1: float, r2: float | None = None) -> float:
    """R* = r1 r2 / (r1 + r2); ``r2=None`` is a flat wall (R* = r1)."""
    return r1 if r2 is None else r1 * r2 / (r1 + r2)


def field_unit(name: str) -> str:
    """The unit a parameter is written in (as in the study's table)."""
    extra = DemParameters.model_fields[name].json_schema_extra
    assert isinstance(extra, dict)
    return str(extra["unit"])


def parameters_from_mapping(data: Mapping[str, Any]) -> DemParameters:
    """Validate a mapping of parameter -> value; missing parameters keep the study's value."""
    if not isinstance(data, Mapping):
        raise InputError("a parameter set must be a mapping of names to values", field="params")
    try:
        return DemParameters.model_validate(dict(data))
    except _FieldProblem as problem:
        raise InputError(problem.reason, field=problem.field) from None
    except ValidationError as err:
        first = err.errors()[0]
        ctx_err = first.get("ctx", {}).get("error")
        if isinstance(ctx_err, _FieldProblem):
            raise InputError(ctx_err.reason, field=ctx_err.field) from None
        raise validation_error_to_input_error(err) from None


def load_parameters_csv(path: str | Path) -> DemParameters:
    """Read the study's ``parameter,value,unit`` table; a row in another unit is refused."""
    p = _existing(path)
    values: dict[str, float] = {}
    header, rows = csv_table(read_text(p, "params"), "params")
    if not {"parameter", "value"} <= set(header):
        raise InputError(f"{p.name} needs the columns parameter,value[,unit]",
                         field="params")
    for row in rows:
        name = (row["parameter"] or "").strip()
        if name not in DemParameters.model_fields:
            raise InputError(f"unknown parameter in {p.name}", field=name or "params")
        if name in values:
            raise InputError(f"{name} appears twice in {p.name}", field=name)
        unit = (row.get("unit") or "").strip()
        if unit and unit != field_unit(name):
            raise InputError(f"written in {unit!r}, expected {field_unit(name)!r}",
                             field=name, hint="convert the value to the table's unit")
        try:
            values[name] = float(row["value"])
        except (TypeError, ValueError):
            raise InputError(f"not a number: {row['value']!r}", field=name) from None
    return parameters_from_mapping(values)


def load_parameters(path: str | Path) -> DemParameters:
    """Read a parameter file: the study's CSV table, or a YAML/JSON mapping (``--params``)."""
    p = _existing(path)
    if p.suffix.lower() == ".csv":
        return load_parameters_csv(p)
    text = read_text(p, "params")
    try:
        data = json.loads(text) if p.suffix.lower() == ".json" else yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as err:
        raise InputError(f"cannot parse {p.name}: {str(err).splitlines()[0]}",
                         field="params") from None
    return parameters_from_mapping(data if data is not None else {})


def _existing(path: str | Path) -> Path:
    p = Path(path)
    if not p.is_file():
        raise InputError(f"no such file: {p}", field="params")
    return p
