"""Where every part sits: the numbers the checks, the meshes and the summary all share.

Deriving placements once (and only here) is what keeps the validation honest: the overlap
check tests exactly the blade positions the mesher will build, not a second formula for them.
Everything is plain floats in metres and radians; no mesh library is imported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Literal

if TYPE_CHECKING:
    from solver.dem.geometry.params import ChopperGeometry

BladeKind = Literal["straight", "l_shaped"]

ROW_TOLERANCE = 1e-6
"""Relative slack when checking that the width is a whole number of row pitches."""


SEAM_GAP_M = 1e-4
"""Gap left on each side of a periodic seam between the two halves of a counter-knife."""


@dataclass(frozen=True)
class BladePlacement:
    """One flail blade: its row, its slot around the rotor and its angle at time zero."""

    row: int
    slot: int
    kind: BladeKind
    angle_rad: float
    y_m: float
    foot_sign: int
    """+1 or -1: the direction along the axis the L-foot points; 0 for a straight blade."""


@dataclass(frozen=True)
class StationaryPlacement:
    """One stationary blade on the housing: in line with a flail row, or between two rows.

    A counter-knife on a periodic seam is two plates, one at each end of the slice, which the
    periodic images join into one knife of the full thickness with a slit of twice
    ``SEAM_GAP_M`` down its middle.
    """

    angle_rad: float
    y_m: float
    thickness_m: float


@dataclass(frozen=True)
class Layout:
    """Derived dimensions of one :class:`ChopperGeometry` (metres, radians)."""

    p: ChopperGeometry

    # --- rotor -------------------------------------------------------------------------
    @property
    def axis_z(self) -> float:
        """Height of the rotor axis: the lowest tip passes ``tip_ground_gap_m`` above ground."""
        return self.p.tip_ground_gap_m + self.p.blade_tip_radius_m

    @property
    def row_count_exact(self) -> float:
        return self.p.width_m / self.p.row_pitch_m

    @property
    def rows(self) -> int:
        return max(1, round(self.row_count_exact))

    @property
    def blades_per_row(self) -> int:
        return self.p.straight_blades_per_row + self.p.l_blades_per_row

    @property
    def blade_outer_face_m(self) -> float:
        """Radius of a blade's outer face, chosen so its corners lie exactly on R_tip.

        R_tip is the radius of the swept tip circle, i.e. of the farthest blade point; the
        corners of the rectangular tip are that point, not the middle of the face.
        """
        half = self.p.blade_width_m / 2.0
        return math.sqrt(max(self.p.blade_tip_radius_m**2 - half**2, 0.0))

    @property
    def pin_radius_m(self) -> float:
        return self.p.blade_tip_radius_m - self.p.blade_length_m

    @property
    def shaft_inscribed_m(self) -> float:
        """Smallest radius of the faceted tube (its facets' mid-lines)."""
        return self.p.shaft_radius_m * math.cos(math.pi / self.p.shaft_sections)

    @property
    def blade_root_m(self) -> float:
        """Radius where a blade plate starts: far enough inside the tube to be hidden by it."""
        half = self.p.blade_width_m / 2.0
        inside = math.sqrt(max(self.shaft_inscribed_m**2 - half**2, 0.0))
        return 0.9 * inside

    @cached_property
    def blades(self) -> tuple[BladePlacement, ...]:
        """All flail blades along the helix.

        Row ``i`` sits at ``y = (i + 1/2) pitch`` and is turned ``i * helix_step`` past row 0;
        its blades are spread evenly around the rotor. L-shaped and straight blades are
        interleaved as evenly as their counts allow (Bresenham), and successive L-feet point
        to alternate sides so the axial load on the rotor balances.
        """
        n = self.blades_per_row
        n_l = self.p.l_blades_per_row
        out: list[BladePlacement] = []
        for row in range(self.rows):
            y = (row + 0.5) * self.p.row_pitch_m
            base = math.radians(self.p.helix_start_deg + row * self.p.helix_step_deg)
            l_seen = 0
            for slot in range(n):
                is_l = (slot + 1) * n_l // n > slot * n_l // n
                sign = 0
                if is_l:
                    sign = 1 if (l_seen + row) % 2 == 0 else -1
                    l_seen += 1
                angle = (base + 2.0 * math.pi * slot / n) % (2.0 * math.pi)
                out.append(BladePlacement(row=row, slot=slot,
                                          kind="l_shaped" if is_l else "straight",
                                          angle_rad=angle, y_m=y, foot_sign=sign))
        return tuple(out)

    # --- housing -----------------------------------------------------------------------
    @property
    def housing_radius_m(self) -> float:
        """Inner radius of the housing: R_tip + clearance, the closest the wall comes."""
        return self.p.blade_tip_radius_m + self.p.clearance_m

    @property
    def arc_start_rad(self) -> float:
        return math.radians(self.p.housing_front_deg)

    @property
    def arc_end_rad(self) -> float:
        return math.radians(self.p.housing_rear_deg)

    @property
    def arc_segments(self) -> int:
        span = self.p.housing_rear_deg - self.p.housing_front_deg
        return max(1, math.ceil(span / self.p.facet_angle_deg - 1e-9))

    @property
    def arc_step_rad(self) -> float:
        return (self.arc_end_rad - self.arc_start_rad) / self.arc_segments

    @property
    def housing_vertex_radius_m(self) -> float:
        """Radius of the arc's polygon corners.

        The faceted arc circumscribes the circle of radius R_tip + clearance, so the facets'
        mid-lines touch it and the clearance is never smaller than asked for anywhere.
        """
        return self.housing_radius_m / math.cos(self.arc_step_rad / 2.0)

    @property
    def arc_angles_rad(self) -> tuple[float, ...]:
        return tuple(self.arc_start_rad + k * self.arc_step_rad
                     for k in range(self.arc_segments + 1))

    def on_arc(self, angle_rad: float, radius_m: float) -> tuple[float, float]:
        """(x, z) of a point at ``radius_m`` from the axis, ``angle_rad`` round from the front."""
        return radius_m * math.cos(angle_rad), self.axis_z + radius_m * math.sin(angle_rad)

    @property
    def front_edge(self) -> tuple[float, float]:
        return self.on_arc(self.arc_start_rad, self.housing_vertex_radius_m)

    @property
    def rear_edge(self) -> tuple[float, float]:
        return self.on_arc(self.arc_end_rad, self.housing_vertex_radius_m)

    @property
    def housing_top_z(self) -> float:
        return self.axis_z + self.housing_vertex_radius_m

    @property
    def stationary_between_rows(self) -> bool:
        """Counter-knives between the flail rows (a reach is given) rather than in line."""
        return self.p.stationary_blade_reach_m is not None

    @property
    def stationary_inner_m(self) -> float:
        """Radius of a stationary blade's inner edge."""
        if self.p.stationary_blade_reach_m is not None:
            return self.p.blade_tip_radius_m - self.p.stationary_blade_reach_m
        return self.housing_radius_m - self.p.stationary_blade_height_m

    @property
    def stationary_height_m(self) -> float:
        """How far a stationary blade stands in from the wall."""
        return self.housing_radius_m - self.stationary_inner_m

    @property
    def stationary_outer_m(self) -> float:
        """Outer end of a stationary blade: just behind the housing shell, so no gap shows."""
        return self.housing_vertex_radius_m + 0.25 * self.stationary_height_m

    @cached_property
    def stationary_blades(self) -> tuple[StationaryPlacement, ...]:
        """Every stationary blade; counter-knives sit on the row boundaries.

        Between rows means at ``y = k pitch``. With walls the ends get none (a knife there
        would stand in the side plate); with periodic ends the seam's knife is split in
        two halves so that a slice has as many knives per row as the full machine's inner
        rows.
        """
        p = self.p
        t = p.stationary_blade_thickness_m
        if not self.stationary_between_rows:
            ys = [((row + 0.5) * p.row_pitch_m, t) for row in range(self.rows)]
        else:
            ys = [(k * p.row_pitch_m, t) for k in range(1, self.rows)]
            if p.ends == "periodic":
                # Faces on the seam itself would coincide with their periodic images, which
                # LIGGGHTS refuses as a corrupt mesh; SEAM_GAP_M keeps them apart.
                half = t / 2.0 - SEAM_GAP_M
                ys += [(SEAM_GAP_M + half / 2.0, half),
                       (p.width_m - SEAM_GAP_M - half / 2.0, half)]
        return tuple(StationaryPlacement(angle_rad=math.radians(a), y_m=y, thickness_m=w)
                     for a in p.stationary_blade_angles_deg for y, w in ys)

    @cached_property
    def stationary_side_gap_m(self) -> float | None:
        """Narrowest gap along the axis between a counter-knife and the band a flail sweeps.

        The band is a blade's plate at every radius the knife spans and, where the knife
        reaches the tips, its L-foot; periodic images count. None for in-line blades, which
        stand outside the tip circle.
        """
        if not self.stationary_between_rows or not self.stationary_blades:
            return None
        p = self.p
        half_t = p.blade_thickness_m / 2.0
        bands: list[tuple[float, float]] = []
        for b in self.blades:
            bands.append((b.y_m - half_t, b.y_m + half_t))
            if b.foot_sign and self.stationary_inner_m < self.blade_outer_face_m:
                lo = b.y_m + half_t if b.foot_sign > 0 else b.y_m - half_t - p.l_foot_length_m
                bands.append((lo, lo + p.l_foot_length_m))
        shifts = (-p.width_m, 0.0, p.width_m) if p.ends == "periodic" else (0.0,)
        return min(max(lo + d - (s.y_m + s.thickness_m / 2.0),
                       (s.y_m - s.thickness_m / 2.0) - (hi + d))
                   for s in self.stationary_blades for lo, hi in bands for d in shifts)

    # --- surfaces along the width ------------------------------------------------------
    @property
    def y_stations(self) -> tuple[float, ...]:
        """Cuts along the axis shared by all swept surfaces (housing, lip, tube, ground)."""
        n = max(1, math.ceil(self.p.width_m / self.p.mesh_cell_m - 1e-9))
        return tuple(self.p.width_m * k / n for k in range(n + 1))

    @property
    def axis_direction(self) -> tuple[float, float, float]:
        """Axis along which positive (right-handed) rotation is the working sense.

        Up-cut turns the front blades upwards, i.e. from +x towards +z, which is positive
        rotation about -y. With this direction ``fix move/mesh rotate ... period T`` needs
        no sign convention in the deck.
        """
        return (0.0, -1.0, 0.0) if self.p.rotor_sense == "up_cut" else (0.0, 1.0, 0.0)


def layout_of(params: ChopperGeometry) -> Layout:
    return Layout(params)
