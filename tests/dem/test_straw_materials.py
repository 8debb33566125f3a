"""Parameter set: the study's table loads, bad values are refused naming the parameter."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from solver.dem.materials import (
    MODEL_FIELDS,
    DemParameters,
    effective_modulus,
    load_parameters,
    load_parameters_csv,
    parameters_from_mapping,
    youngs_modulus,
)
from solver.errors import InputError

CSV = Path(__file__).resolve().parents[2] / "examples" / "reference_dem_parameters.csv"


def test_reference_table_loads_and_equals_defaults() -> None:
    loaded = load_parameters_csv(CSV)
    assert loaded == DemParameters()
    assert loaded.bond_normal_stiffness_per_area == 7.6e8
    assert loaded.sphere_contact_radius == 0.65


def test_every_table_row_is_a_field() -> None:
    rows = [line.split(",")[0] for line in CSV.read_text().splitlines()[1:] if line]
    assert set(rows) == set(DemParameters.model_fields) - set(MODEL_FIELDS)
    assert set(MODEL_FIELDS) <= set(DemParameters.model_fields)


def test_si_views_and_derived_moduli() -> None:
    p = DemParameters()
    assert p.straw_youngs_modulus == pytest.approx(2.0 * 1.0e6 * 1.4)
    assert p.bond_radius_m == pytest.approx(1.1 * 0.55e-3)
    assert youngs_modulus(7.9e10, 0.3) == pytest.approx(2.054e11)
    # Two equal straws: E* = E / (2 (1 - nu^2)).
    e = p.straw_youngs_modulus
    assert effective_modulus(e, 0.4, e, 0.4) == pytest.approx(e / (2 * 0.84))


def test_study_table_inconsistency_is_reported_not_refused() -> None:
    notes = DemParameters().consistency_notes()
    assert any("straw_wall_thickness" in n for n in notes)
    assert any("circle of sphere centres" in n for n in notes)
    assert parameters_from_mapping({"straw_inner_diameter": 4.4}).consistency_notes() == []


@pytest.mark.parametrize(
    ("field", "value", "reason"),
    [
        ("straw_shear_modulus", -1.0, "greater than 0"),
        ("blade_shear_modulus", 0.0, "greater than 0"),
        ("bond_normal_strength", -5.0, "greater than 0"),
        ("bond_tangential_strength", 0.0, "greater than 0"),
        ("jkr_surface_energy_straw_straw", -0.1, "greater than or equal to 0"),
        ("straw_poisson_ratio", 0.5, "less than 0.5"),
        ("blade_poisson_ratio", -1.0, "greater than -1"),
        ("restitution_straw_blade", 0.0, "greater than 0"),
        ("restitution_straw_straw", 1.01, "less than or equal to 1"),
        ("straw_inner_diameter", 6.6, "smaller than the outer diameter"),
        ("sphere_contact_radius", 0.5, "smaller than the geometric radius"),
        ("sphere_geometric_radius", 3.4, "larger than the straw"),
        ("bond_normal_range", 8e8, "stiffnesses <= 0"),
        ("no_such_parameter", 1.0, "Extra inputs"),
    ],
)
def test_bad_value_names_the_field(field: str, value: float, reason: str) -> None:
    with pytest.raises(InputError) as err:
        # a big geometric radius needs a bigger contact radius to reach its own check
        extra = {"sphere_contact_radius": 3.5} if field == "sphere_geometric_radius" else {}
        parameters_from_mapping({field: value, **extra})
    assert err.value.field == field
    assert reason in err.value.message


def test_csv_row_in_wrong_unit_is_refused(tmp_path: Path) -> None:
    bad = tmp_path / "p.csv"
    bad.write_text("parameter,value,unit\nsphere_geometric_radius,0.00055,m\n")
    with pytest.raises(InputError) as err:
        load_parameters(bad)
    assert err.value.field == "sphere_geometric_radius"
    assert "'mm'" in err.value.message


def test_csv_unknown_and_duplicate_rows(tmp_path: Path) -> None:
    unknown = tmp_path / "u.csv"
    unknown.write_text("parameter,value,unit\nstraw_colour,3,-\n")
    with pytest.raises(InputError, match="unknown") as err:
        load_parameters(unknown)
    assert err.value.field == "straw_colour"
    dup = tmp_path / "d.csv"
    dup.write_text("parameter,value\ntime_step,1e-6\ntime_step,2e-6\n")
    with pytest.raises(InputError, match="twice"):
        load_parameters(dup)


def test_yaml_and_json_params_override_only_what_they_name(tmp_path: Path) -> None:
    y = tmp_path / "p.yaml"
    y.write_text("bond_normal_stiffness_per_area: 1.5e9\nstraw_density: 300\n")
    p = load_parameters(y)
    assert p.bond_normal_stiffness_per_area == 1.5e9
    assert p.straw_density == 300
    assert p.bond_tangential_stiffness_per_area == 6.8e8
    j = tmp_path / "p.json"
    j.write_text(json.dumps({"straw_poisson_ratio": 0.7}))
    with pytest.raises(InputError) as err:
        load_parameters(j)
    assert err.value.field == "straw_poisson_ratio"


def test_missing_file_and_unparsable_file(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no such file"):
        load_parameters(tmp_path / "nope.yaml")
    broken = tmp_path / "b.json"
    broken.write_text("{not json")
    with pytest.raises(InputError, match="cannot parse"):
        load_parameters(broken)
