"""Cross-field checks: can this chopper be built, and will its simulation mean anything?

Each check raises :class:`InputError` naming the one parameter a user would change, with the
numbers that conflict, because "invalid geometry" after a night of queueing helps nobody.
The blade-overlap test works on the same placements the mesher uses (:mod:`.layout`), with
every part bounded by a box in cylindrical coordinates (axial, radial, angular interval).
That bound is conservative for the angle (it uses the part's innermost radius), so it may
refuse a layout whose plates would just miss each other, never accept one whose plates cross.
"""

from __future__ import annotations

import itertools
import math
from typing import TYPE_CHECKING

import numpy as np

from solver.dem.geometry.layout import ROW_TOLERANCE, Layout, layout_of
from solver.dem.geometry.regions import INLET_GAP_M
from solver.errors import InputError

if TYPE_CHECKING:
    from solver.dem.geometry.params import ChopperGeometry

_TOL = 1e-9
"""Metres (and radians) below which two parts are taken as touching, not overlapping."""


def check_geometry(p: ChopperGeometry) -> None:
    """Raise :class:`InputError` for the first physical impossibility found."""
    lay = layout_of(p)
    _check_slice(p, lay)
    _check_blades(p, lay)
    _check_housing(p, lay)
    _check_field(p)
    _check_blade_overlaps(p, lay)
    _check_stationary(p, lay)  # after the blades: knives are fitted to a rotor that exists


def _check_slice(p: ChopperGeometry, lay: Layout) -> None:
    if p.width_m > p.rotor_length_m + _TOL:
        raise InputError(f"the simulated width {p.width_m} m is wider than the rotor "
                         f"({p.rotor_length_m} m)", field="width_m",
                         hint="use rotor_length_m for the full width")
    exact = lay.row_count_exact
    if exact < 1.0 - ROW_TOLERANCE or abs(exact - round(exact)) > ROW_TOLERANCE * exact:
        raise InputError(
            f"width {p.width_m} m is not a whole number of row pitches ({exact:.4g} x "
            f"{p.row_pitch_m} m)", field="row_pitch_m",
            hint="the slice must cut the rotor between blade rows",
        )
    if lay.blades_per_row < 1:
        raise InputError("a row needs at least one blade", field="straight_blades_per_row",
                         hint="set straight_blades_per_row or l_blades_per_row to 1 or more")


def _check_blades(p: ChopperGeometry, lay: Layout) -> None:
    if p.shaft_radius_m >= p.blade_tip_radius_m:
        raise InputError(f"the shaft radius {p.shaft_radius_m} m reaches the blade-tip radius "
                         f"{p.blade_tip_radius_m} m", field="shaft_radius_m")
    if lay.pin_radius_m < p.shaft_radius_m - _TOL:
        raise InputError(
            f"a {p.blade_length_m} m blade does not fit between the shaft "
            f"({p.shaft_radius_m} m) and the tip circle ({p.blade_tip_radius_m} m)",
            field="blade_length_m",
            hint=f"at most {p.blade_tip_radius_m - p.shaft_radius_m:.4g} m",
        )
    if p.blade_width_m / 2.0 >= lay.shaft_inscribed_m:
        raise InputError(f"a blade {p.blade_width_m} m wide is wider than the shaft",
                         field="blade_width_m")
    if p.blade_thickness_m > p.row_pitch_m + _TOL:
        raise InputError(f"blades {p.blade_thickness_m} m thick do not fit in rows "
                         f"{p.row_pitch_m} m apart", field="row_pitch_m")
    if p.l_blades_per_row and p.blade_thickness_m >= lay.blade_outer_face_m - lay.pin_radius_m:
        raise InputError("the bent foot of an L-blade would be longer than the blade's "
                         "radial length", field="blade_thickness_m")
    for blade in lay.blades:
        lo, hi = _axial_extent(p, blade.y_m, blade.foot_sign)
        if lo < -_TOL or hi > p.width_m + _TOL:
            field = "l_foot_length_m" if blade.foot_sign else "row_pitch_m"
            raise InputError(
                f"blade (row {blade.row}, slot {blade.slot}) reaches past the end of the "
                f"simulated slice (y from {lo:.4g} to {hi:.4g} m, slice 0 to {p.width_m} m)",
                field=field, hint="shorter L-feet or a larger row pitch",
            )


def _axial_extent(p: ChopperGeometry, y: float, foot_sign: int) -> tuple[float, float]:
    half = p.blade_thickness_m / 2.0
    lo, hi = y - half, y + half
    if foot_sign > 0:
        hi += p.l_foot_length_m
    elif foot_sign < 0:
        lo -= p.l_foot_length_m
    return lo, hi


def _check_housing(p: ChopperGeometry, lay: Layout) -> None:
    _, front_z = lay.front_edge
    rear_x, rear_z = lay.rear_edge
    if front_z <= 0.0:
        raise InputError(f"the housing's front edge ({front_z:.4g} m) is at or below the ground",
                         field="housing_front_deg", hint="a larger (less negative) angle")
    if rear_z <= 0.0:
        raise InputError(f"the housing's rear edge ({rear_z:.4g} m) is at or below the ground: "
                         "there would be no outlet", field="housing_rear_deg",
                         hint="a smaller angle")
    if p.inlet_height_m > front_z + _TOL:
        raise InputError(
            f"the inlet ({p.inlet_height_m} m) is taller than the housing's front opening "
            f"({front_z:.4g} m above the ground)", field="inlet_height_m",
            hint="lower the inlet, or move housing_front_deg up towards 0",
        )
    foremost = lay.housing_vertex_radius_m + INLET_GAP_M
    if p.inlet_start_m < foremost:
        raise InputError(
            f"the straw-insertion box ({p.inlet_start_m} m ahead of the axis) would overlap "
            f"the housing (which reaches {lay.housing_vertex_radius_m:.4g} m)",
            field="inlet_start_m", hint=f"at least {foremost:.4g} m",
        )
    if p.landing_start_m < -rear_x:
        raise InputError(
            f"the landing strip ({p.landing_start_m} m behind the axis) starts in front of the "
            f"outlet ({-rear_x:.4g} m behind the axis)", field="landing_start_m",
            hint=f"at least {-rear_x:.4g} m",
        )


def _check_stationary(p: ChopperGeometry, lay: Layout) -> None:
    if not p.stationary_blade_angles_deg:
        return
    if lay.stationary_between_rows:
        _check_counter_knives(p, lay)
    else:
        gap = lay.stationary_inner_m - p.blade_tip_radius_m
        if gap <= _TOL:
            raise InputError(
                f"stationary blades {p.stationary_blade_height_m} m high reach the blade-tip "
                f"circle (clearance {p.clearance_m} m)", field="stationary_blade_height_m",
                hint=f"lower than {p.clearance_m} m, a larger clearance, or counter-knives "
                "between the rows (stationary_blade_reach_m)",
            )
    if p.stationary_blade_thickness_m > p.row_pitch_m + _TOL:
        raise InputError("stationary blades are thicker than the row pitch",
                         field="stationary_blade_thickness_m")
    half = math.degrees(math.atan2(p.stationary_blade_width_m / 2.0, lay.stationary_inner_m))
    angles = p.stationary_blade_angles_deg
    for i, a in enumerate(angles):
        if not p.housing_front_deg + half <= a <= p.housing_rear_deg - half:
            raise InputError(
                f"stationary blade at {a} deg is not on the housing (arc from "
                f"{p.housing_front_deg} to {p.housing_rear_deg} deg, blade half-width "
                f"{half:.3g} deg)", field=f"stationary_blade_angles_deg.{i}",
            )
    ordered = sorted(angles)
    for a, b in itertools.pairwise(ordered):
        if b - a < 2.0 * half - _TOL:
            raise InputError(f"stationary blades at {a} and {b} deg overlap",
                             field="stationary_blade_angles_deg")


def _check_counter_knives(p: ChopperGeometry, lay: Layout) -> None:
    """Knives between the rows: one way to size them, clear of the tube, the wall and flails."""
    if "stationary_blade_height_m" in p.model_fields_set:
        raise InputError("give stationary blades a height (in line with the rows) or a reach "
                         "(between the rows), not both", field="stationary_blade_height_m",
                         hint="set stationary_blade_reach_m to null for blades in line "
                         "with the rows; a counter-knife's height is the clearance plus its "
                         "reach")
    reach = p.stationary_blade_reach_m
    if lay.stationary_inner_m <= p.shaft_radius_m + _TOL:
        raise InputError(f"counter-knives reaching {reach} m inside the tip circle run into the "
                         f"rotor tube (radius {p.shaft_radius_m} m)",
                         field="stationary_blade_reach_m",
                         hint=f"less than {p.blade_tip_radius_m - p.shaft_radius_m:.4g} m")
    if lay.stationary_height_m <= _TOL:
        raise InputError(f"counter-knives with a reach of {reach} m do not stand in from the "
                         f"housing wall (clearance {p.clearance_m} m)",
                         field="stationary_blade_reach_m",
                         hint=f"more than {-p.clearance_m} m")
    side = lay.stationary_side_gap_m
    if side is not None and side <= _TOL:
        raise InputError(f"counter-knives {p.stationary_blade_thickness_m} m thick cross the "
                         f"band a flail sweeps (side gap {side * 1000:.3g} mm)",
                         field="stationary_blade_thickness_m",
                         hint="thinner knives, shorter L-feet or a larger row pitch")


def _check_field(p: ChopperGeometry) -> None:
    if p.tip_ground_gap_m >= p.stubble_height_m:
        raise InputError(
            f"the blade tips pass {p.tip_ground_gap_m} m above the ground, above the "
            f"{p.stubble_height_m} m stubble: nothing would be chopped", field="tip_ground_gap_m",
        )


def _check_blade_overlaps(p: ChopperGeometry, lay: Layout) -> None:
    """Refuse layouts where two blades (or an L-foot and another blade) cross."""
    parts: list[tuple[int, int, bool, float, float, float, float, float]] = []
    half_w = p.blade_width_m / 2.0
    r_out = lay.blade_outer_face_m
    for idx, b in enumerate(lay.blades):
        half_t = p.blade_thickness_m / 2.0
        parts.append((idx, b.row, False, b.y_m - half_t, b.y_m + half_t,
                      p.shaft_radius_m, r_out, b.angle_rad))
        if b.foot_sign:
            a0 = b.y_m + half_t if b.foot_sign > 0 else b.y_m - half_t - p.l_foot_length_m
            parts.append((idx, b.row, True, a0, a0 + p.l_foot_length_m,
                          r_out - p.blade_thickness_m, r_out, b.angle_rad))
    arr = np.array([q[3:] for q in parts], dtype=float)
    owner = np.array([q[0] for q in parts])
    row = np.array([q[1] for q in parts])
    foot = np.array([q[2] for q in parts])
    ylo, yhi, rlo, rhi, ang = arr.T
    half_ang = np.arctan2(half_w, rlo)

    axial = np.minimum(yhi[:, None], yhi[None, :]) - np.maximum(ylo[:, None], ylo[None, :])
    radial = np.minimum(rhi[:, None], rhi[None, :]) - np.maximum(rlo[:, None], rlo[None, :])
    dang = np.abs((ang[:, None] - ang[None, :] + math.pi) % (2.0 * math.pi) - math.pi)
    angular = half_ang[:, None] + half_ang[None, :] - dang
    clash = (axial > _TOL) & (radial > _TOL) & (angular > _TOL)
    clash &= owner[:, None] != owner[None, :]
    clash = np.triu(clash, 1)
    hits = np.argwhere(clash)
    if not len(hits):
        return
    i, j = (int(v) for v in hits[0])
    bi, bj = lay.blades[owner[i]], lay.blades[owner[j]]
    where = (f"blade row {bi.row} slot {bi.slot} ({math.degrees(bi.angle_rad):.1f} deg) and "
             f"row {bj.row} slot {bj.slot} ({math.degrees(bj.angle_rad):.1f} deg)")
    if foot[i] or foot[j]:
        raise InputError(f"an L-foot runs into another blade: {where}", field="l_foot_length_m",
                         hint="shorter feet, a larger row pitch or another helix step")
    if row[i] == row[j]:
        raise InputError(f"blades of one row overlap: {where}", field="blade_width_m",
                         hint="narrower blades or fewer blades per row")
    raise InputError(f"blades of neighbouring rows overlap: {where}", field="row_pitch_m")
