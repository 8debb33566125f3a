"""The chopper geometry: measured back from the written STL files, not from our own numbers.

The STL files are read by a small reader written here (the way LIGGGHTS reads them: line by
line, normals from the vertex order) and, where components are needed, by trimesh's loader.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import trimesh

from solver.dem.geometry import (
    ChopperGeometry,
    GeometryFiles,
    build_geometry,
    geometry_summary,
    layout_of,
    parse_geometry,
)
from solver.dem.geometry.layout import SEAM_GAP_M
from solver.errors import InputError


def read_ascii_stl(path: Path) -> np.ndarray:
    """(n, 3, 3) triangles of an ASCII STL; fails on anything LIGGGHTS' reader would refuse."""
    lines = [ln.split() for ln in path.read_text(encoding="ascii").splitlines() if ln.strip()]
    assert lines[0][0] == "solid" and lines[-1][0] == "endsolid"
    tris: list[list[list[float]]] = []
    current: list[list[float]] | None = None
    for words in lines[1:-1]:
        key = words[0]
        if key == "facet":
            assert words[1] == "normal" and current is None
            current = []
        elif key == "vertex":
            assert current is not None
            current.append([float(w) for w in words[1:4]])
        elif key == "endfacet":
            assert current is not None and len(current) == 3
            tris.append(current)
            current = None
        else:
            assert key in ("outer", "endloop"), key
    return np.array(tris, dtype=float)


def load_mesh(path: Path) -> trimesh.Trimesh:
    mesh = trimesh.load(path)
    assert isinstance(mesh, trimesh.Trimesh)
    return mesh


def winding_normals(tris: np.ndarray) -> np.ndarray:
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    return n / np.linalg.norm(n, axis=1)[:, None]


def _seg_dist(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from the 2-D point p to segments a-b (arrays of segments)."""
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab),
                                                              1e-300), 0.0, 1.0)
    return np.linalg.norm(a + t[:, None] * ab - p, axis=1)


def nearest_to_axis(tris: np.ndarray, axis_z: float) -> float:
    """Smallest distance from the rotor axis (y-parallel line x = 0, z = axis_z) to triangles.

    Projected on the x-z plane a triangle's distance to the axis is the distance from the
    axis point to the projected triangle; the axis lies outside every part measured here.
    """
    xz = tris[:, :, [0, 2]] - np.array([0.0, axis_z])
    origin = np.zeros((len(tris), 2))
    d = [_seg_dist(origin, xz[:, i], xz[:, (i + 1) % 3]) for i in range(3)]
    return float(np.min(d))


def radii(points: np.ndarray, axis_z: float) -> np.ndarray:
    return np.hypot(points[..., 0], points[..., 2] - axis_z)


@pytest.fixture(scope="module")
def default_build(tmp_path_factory: pytest.TempPathFactory) -> GeometryFiles:
    return build_geometry(ChopperGeometry(), tmp_path_factory.mktemp("default"))


def _path(files: GeometryFiles, name: Any) -> Path:
    part = files.part(name)
    assert part is not None, name
    return part.path


@pytest.mark.parametrize("clearance", [0.06, 0.08, 0.105, 0.14])
def test_housing_minus_farthest_blade_point_is_the_clearance(tmp_path: Path,
                                                             clearance: float) -> None:
    files = build_geometry(ChopperGeometry(clearance_m=clearance), tmp_path)
    axis_z = files.rotor_axis.point[2]
    rotor = read_ascii_stl(_path(files, "rotor"))
    housing = read_ascii_stl(_path(files, "housing"))
    tip = float(radii(rotor.reshape(-1, 3), axis_z).max())
    wall = nearest_to_axis(housing, axis_z)
    assert tip == pytest.approx(0.25, abs=1e-12)
    assert wall - tip == pytest.approx(clearance, abs=1e-9)


def test_stationary_blades_in_line_leave_the_gap_they_promise(tmp_path: Path) -> None:
    p = ChopperGeometry(stationary_blade_reach_m=None)
    files = build_geometry(p, tmp_path)
    axis_z = files.rotor_axis.point[2]
    stat = read_ascii_stl(_path(files, "stationary_blades"))
    gap = nearest_to_axis(stat, axis_z) - p.blade_tip_radius_m
    assert gap == pytest.approx(p.clearance_m - p.stationary_blade_height_m, abs=1e-9)
    # Their angular position, from the triangles' centre.
    c = stat.reshape(-1, 3).mean(axis=0)
    assert math.degrees(math.atan2(c[2] - axis_z, c[0])) == pytest.approx(60.0, abs=1e-6)


@pytest.mark.parametrize("clearance", [0.08, 0.12])
def test_counter_knives_stand_between_the_rows_inside_the_tip_circle(
        tmp_path: Path, clearance: float) -> None:
    """Measured from the STL: the reach holds for any clearance, the side gap is as reported.

    The side gap is measured against the rotor's own triangles: every rotor vertex farther
    out than the knives' inner edge, folded onto the slice's period.
    """
    p = ChopperGeometry(clearance_m=clearance)  # the default: counter-knives, reach 4 cm
    files = build_geometry(p, tmp_path)
    axis_z = files.rotor_axis.point[2]
    tris = read_ascii_stl(_path(files, "stationary_blades"))
    assert nearest_to_axis(tris, axis_z) == pytest.approx(0.25 - 0.04, abs=1e-9)
    knives = tris.reshape(-1, 3)
    # One whole knife between the two rows, and the seam's knife as two halves.
    ys = np.unique(np.round(knives[:, 1], 9))
    assert ys.tolist() == pytest.approx([SEAM_GAP_M, 0.003, 0.097, 0.103, 0.197,
                                         0.2 - SEAM_GAP_M])
    rotor = read_ascii_stl(_path(files, "rotor")).reshape(-1, 3)
    swept = rotor[radii(rotor, axis_z) > 0.21 + 1e-9][:, 1]
    folded = np.concatenate([swept, swept - p.width_m, swept + p.width_m])
    knife_faces = np.array([0.003, 0.097, 0.103, 0.197])
    measured = min(float(np.abs(folded - y).min()) for y in knife_faces)
    assert measured == pytest.approx(files.summary["stationary_side_gap_m"], abs=1e-9)
    assert files.summary["stationary_side_gap_m"] == pytest.approx(0.003, abs=1e-9)
    assert files.summary["stationary_layout"] == "between_rows"
    assert files.summary["stationary_gap_m"] == pytest.approx(-0.04)


def test_counter_knives_with_walls_leave_the_ends_free(tmp_path: Path) -> None:
    p = ChopperGeometry(width_m=0.3, ends="walls", stationary_blade_reach_m=0.03)
    knives = read_ascii_stl(_path(build_geometry(p, tmp_path), "stationary_blades"))
    centres = np.unique(np.round(knives.reshape(-1, 3)[:, 1], 9))
    assert centres.tolist() == pytest.approx([0.097, 0.103, 0.197, 0.203])


def test_blade_counts_kinds_and_helical_phases(tmp_path: Path) -> None:
    p = ChopperGeometry(width_m=0.3, helix_step_deg=25.0, helix_start_deg=10.0,
                        straight_blades_per_row=2, l_blades_per_row=2)
    files = build_geometry(p, tmp_path)
    axis_z = files.rotor_axis.point[2]
    rotor = load_mesh(_path(files, "rotor"))
    parts = rotor.split()
    tube_radius = p.shaft_radius_m
    blades = [m for m in parts if radii(m.vertices, axis_z).max() > tube_radius * 1.5]
    assert len(parts) == 1 + len(blades)
    assert len(blades) == 3 * 4
    by_row: dict[int, list[tuple[float, int]]] = {}
    for b in blades:
        v = b.vertices
        inner = v[radii(v, axis_z) < radii(v, axis_z).min() + 1e-9]
        row = round(inner[:, 1].mean() / p.row_pitch_m - 0.5)
        c = v.mean(axis=0)
        angle = math.degrees(math.atan2(c[2] - axis_z, c[0])) % 360.0
        by_row.setdefault(row, []).append((angle, len(b.faces)))
        assert b.is_watertight and b.volume > 0  # closed, normals outwards
    assert sorted(by_row) == [0, 1, 2]
    for row, found in by_row.items():
        expected = sorted((10.0 + 25.0 * row + 90.0 * k) % 360.0 for k in range(4))
        assert [a for a, _ in sorted(found)] == pytest.approx(expected, abs=1e-6)
        faces = sorted(n for _, n in found)
        assert faces == [12, 12, 20, 20]  # two plain plates, two L-prisms


def test_every_stl_is_ascii_with_the_triangle_counts_of_its_parts(
        default_build: GeometryFiles) -> None:
    p = ChopperGeometry()
    lay = layout_of(p)
    n_y = math.ceil(p.width_m / p.mesh_cell_m)
    n_arc = math.ceil((p.housing_rear_deg - p.housing_front_deg) / p.facet_angle_deg)
    lip = math.ceil((p.blade_tip_radius_m + p.tip_ground_gap_m - p.inlet_height_m)
                    / p.mesh_cell_m)
    x_len = p.inlet_start_m + p.inlet_length_m + p.landing_start_m + p.landing_length_m
    n_x = math.ceil(x_len / p.mesh_cell_m - 1e-9)
    n_blades = len(lay.blades)
    n_l = p.l_blades_per_row * lay.rows
    expected = {
        "rotor": 2 * p.shaft_sections * n_y + 2 * p.shaft_sections
        + 12 * (n_blades - n_l) + 20 * n_l,
        "housing": 2 * (n_arc + lip) * n_y,
        "stationary_blades": 12 * len(lay.stationary_blades),
        "ground": 2 * n_x * n_y,
    }
    assert {part.name for part in default_build.parts} == set(expected)
    for part in default_build.parts:
        assert part.path.read_bytes()[:6] == b"solid "
        tris = read_ascii_stl(part.path)
        assert len(tris) == expected[part.name] == part.triangles, part.name
        assert len(load_mesh(part.path).faces) == len(tris)
        assert part.smallest_angle_deg > 0.5  # above LIGGGHTS' sliver warning


def test_housing_faces_the_rotor_and_the_ground_faces_up(default_build: GeometryFiles) -> None:
    axis_z = default_build.rotor_axis.point[2]
    housing = read_ascii_stl(_path(default_build, "housing"))
    n = winding_normals(housing)
    to_axis = np.array([0.0, 0.0, axis_z]) - housing.mean(axis=1)
    to_axis[:, 1] = 0.0
    assert np.all(np.einsum("ij,ij->i", n, to_axis) > 0)
    assert np.allclose(n[:, 1], 0.0)
    ground = read_ascii_stl(_path(default_build, "ground"))
    assert np.allclose(winding_normals(ground), [0.0, 0.0, 1.0])
    assert np.allclose(ground[:, :, 2], 0.0)


def test_side_walls_close_the_chamber_facing_inwards(tmp_path: Path) -> None:
    p = ChopperGeometry(ends="walls")
    files = build_geometry(p, tmp_path)
    walls = read_ascii_stl(_path(files, "side_walls"))
    n = winding_normals(walls)
    at_start = np.allclose(walls[:, :, 1], 0.0, atol=1e-12)
    at_end = np.allclose(walls[:, :, 1], p.width_m)
    assert not at_start and not at_end  # both ends present
    y = walls[:, 0, 1]
    assert np.allclose(n[y < p.width_m / 2], [0.0, 1.0, 0.0])
    assert np.allclose(n[y > p.width_m / 2], [0.0, -1.0, 0.0])
    assert not files.periodic_y
    assert files.domain.lo[1] < 0.0 and files.domain.hi[1] > p.width_m


def test_changing_clearance_moves_only_housing_and_stationary_blades(tmp_path: Path) -> None:
    a = build_geometry(ChopperGeometry(clearance_m=0.08), tmp_path / "a")
    b = build_geometry(ChopperGeometry(clearance_m=0.12), tmp_path / "b")
    for name in ("rotor", "ground"):
        assert _path(a, name).read_bytes() == _path(b, name).read_bytes(), name
    for name in ("housing", "stationary_blades"):
        assert _path(a, name).read_bytes() != _path(b, name).read_bytes(), name
    assert a.inlet == b.inlet and a.sampling_areas == b.sampling_areas
    assert a.rotor_axis == b.rotor_axis
    assert a.summary["housing_inner_radius_m"] == pytest.approx(0.33)
    assert b.summary["housing_inner_radius_m"] == pytest.approx(0.37)


def test_domain_holds_every_mesh_and_region(default_build: GeometryFiles) -> None:
    dom = default_build.domain
    for part in default_build.parts:
        pts = read_ascii_stl(part.path).reshape(-1, 3)
        assert dom.contains(pts).all(), part.name
    for box in (default_build.inlet, default_build.landing, *default_build.sampling_areas):
        assert dom.contains([box.lo, box.hi]).all()
    # Periodic ends: the box is exactly the slice along the axis.
    assert (dom.lo[1], dom.hi[1]) == (0.0, 0.2)
    assert default_build.periodic_y


def test_regions_are_where_the_straw_goes(default_build: GeometryFiles) -> None:
    p = ChopperGeometry()
    housing = read_ascii_stl(_path(default_build, "housing")).reshape(-1, 3)
    inlet, out = default_build.inlet, default_build.outlet
    assert inlet.lo[0] > housing[:, 0].max()  # in front of the machine
    assert inlet.size[2] == pytest.approx(p.stubble_height_m)
    # The outlet plane is under the housing's rear edge, behind the rotor.
    behind = housing[housing[:, 0] < 0.0]
    rear_edge = behind[np.argmin(behind[:, 2])]
    assert out.plane_x_m == pytest.approx(rear_edge[0])
    assert out.opening.hi[2] == pytest.approx(rear_edge[2])
    assert out.opening.hi[2] == pytest.approx(default_build.summary["outlet_height_m"])
    areas = default_build.sampling_areas
    assert len(areas) == 5
    assert sum(a.size[0] for a in areas) == pytest.approx(p.landing_length_m)
    assert all(a.hi[0] <= out.plane_x_m for a in areas)
    assert areas[0].hi[0] > areas[-1].hi[0]  # nearest the outlet first
    assert len(default_build.width_strips) == 5


def test_rotor_axis_direction_turns_the_front_blades_up() -> None:
    for sense, dz_sign in (("up_cut", 1.0), ("down_cut", -1.0)):
        lay = layout_of(ChopperGeometry(rotor_sense=sense))
        m = trimesh.transformations.rotation_matrix(0.01, lay.axis_direction,
                                                    (0.0, 0.0, lay.axis_z))
        front = np.array([0.25, 0.1, lay.axis_z, 1.0])
        assert np.sign((m @ front)[2] - lay.axis_z) == dz_sign


def test_full_width_rotor_has_every_row(tmp_path: Path) -> None:
    p = ChopperGeometry(width_m=2.4)
    summary = geometry_summary(p)
    assert summary["blade_rows"] == 24 and summary["blades_total"] == 72
    assert summary["l_blades"] == 48 and summary["straight_blades"] == 24
    assert summary["helix_periodic"] is True
    files = build_geometry(p, tmp_path)
    rotor = read_ascii_stl(files.rotor).reshape(-1, 3)
    assert rotor[:, 1].min() == pytest.approx(0.0) and rotor[:, 1].max() == pytest.approx(2.4)


def test_summary_numbers(default_build: GeometryFiles) -> None:
    s = default_build.summary
    assert s["blade_tip_radius_m"] == 0.25 and s["clearance_m"] == 0.1
    assert s["housing_inner_radius_m"] == pytest.approx(0.35)
    assert s["axis_height_m"] == pytest.approx(0.30)
    assert s["blades_total"] == 6 and s["stationary_blades"] == 3  # the seam's in halves
    assert s["stationary_gap_m"] == pytest.approx(-0.04)
    assert s["stationary_side_gap_m"] == pytest.approx(0.003)
    in_line = geometry_summary(ChopperGeometry(stationary_blade_reach_m=None))
    assert in_line["stationary_blades"] == 2 and "stationary_side_gap_m" not in in_line
    assert in_line["stationary_gap_m"] == pytest.approx(0.06)
    assert geometry_summary(ChopperGeometry()) == s
    assert geometry_summary(ChopperGeometry(helix_step_deg=50.0))["helix_periodic"] is False


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"clearance_m": 0.0}, "clearance_m"),
        ({"clearance_m": -0.02}, "clearance_m"),
        ({"shaft_radius_m": -0.1}, "shaft_radius_m"),
        ({"stationary_blade_reach_m": None, "stationary_blade_height_m": 0.1},
         "stationary_blade_height_m"),
        ({"stationary_blade_reach_m": None, "clearance_m": 0.03}, "stationary_blade_height_m"),
        ({"stationary_blade_height_m": 0.02}, "stationary_blade_height_m"),  # and a reach
        ({"straight_blades_per_row": 4, "l_blades_per_row": 4, "blade_width_m": 0.1},
         "blade_width_m"),
        ({"l_blades_per_row": 1, "straight_blades_per_row": 2, "helix_step_deg": 0.0,
          "l_foot_length_m": 0.05}, "l_foot_length_m"),
        ({"l_foot_length_m": 0.09}, "l_foot_length_m"),
        ({"inlet_height_m": 0.35}, "inlet_height_m"),
        ({"width_m": 0.25}, "row_pitch_m"),
        ({"width_m": 3.0}, "width_m"),
        ({"blade_length_m": 0.2}, "blade_length_m"),
        ({"tip_ground_gap_m": 0.25}, "tip_ground_gap_m"),
        ({"housing_rear_deg": 260.0}, "housing_rear_deg"),
        ({"housing_front_deg": 10.0}, "housing_front_deg"),
        ({"housing_front_deg": -40.0}, "inlet_height_m"),
        ({"stationary_blade_angles_deg": [60.0, 250.0]}, "stationary_blade_angles_deg.1"),
        ({"stationary_blade_angles_deg": [60.0, 62.0]}, "stationary_blade_angles_deg"),
        ({"stationary_blade_reach_m": 0.18}, "stationary_blade_reach_m"),
        ({"stationary_blade_reach_m": -0.1}, "stationary_blade_reach_m"),
        ({"stationary_blade_reach_m": 0.04, "stationary_blade_thickness_m": 0.02},
         "stationary_blade_thickness_m"),
        ({"stationary_blade_reach_m": 0.04, "stationary_blade_height_m": 0.05},
         "stationary_blade_height_m"),
        ({"inlet_start_m": 0.3}, "inlet_start_m"),
        ({"landing_start_m": 0.2}, "landing_start_m"),
        ({"straight_blades_per_row": 0, "l_blades_per_row": 0}, "straight_blades_per_row"),
        ({"ends": "open"}, "ends"),
        ({"clearence_m": 0.1}, "clearence_m"),
    ],
)
def test_bad_geometry_is_refused_naming_the_parameter(overrides: dict[str, Any],
                                                      field: str) -> None:
    with pytest.raises(InputError) as err:
        parse_geometry(overrides, field_prefix="geometry")
    assert err.value.field == f"geometry.{field}"
    assert err.value.message


def test_cross_field_problems_raise_input_error_on_construction_too() -> None:
    with pytest.raises(InputError) as err:
        ChopperGeometry(clearance_m=0.12, stationary_blade_height_m=0.12,
                        stationary_blade_reach_m=None)
    assert err.value.field == "stationary_blade_height_m"
    assert "blade-tip circle" in err.value.message


def test_geometry_is_valid_over_the_study_clearance_range() -> None:
    for cm in (6.0, 8.0, 10.0, 10.5, 12.0, 14.0):
        assert geometry_summary(ChopperGeometry(clearance_m=cm / 100.0))["clearance_m"] == cm / 100
