"""Where the straw spends its time in the machine once the blades have reached it.

A straw is chopped only while it is in the blades' reach: between the pin circle and the
tip circle, and above the tips' lowest pass over the ground. R1 follows how often a straw
is struck (docs/device-record.md), so the share of its time it spends there, against on the
ground under the rotor or beyond the tips, is what says why a faster rotor strikes it more
often or not. Counted over sphere-frames of the dumps: every sphere of the given straws
(stubble left out) in every frame from the straw's first break on, while it is between the
outlet plane and the front lip.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from solver.dem.post.readers import Frame

ZONES = ("inside_pins", "blades", "beyond_tips", "ground")


@dataclass(frozen=True)
class Reach:
    """The rotor's reach in the x-z plane (axis along y at x = 0)."""

    axis_z_m: float
    pin_radius_m: float
    tip_radius_m: float
    ground_reach_z_m: float  # the tips' lowest pass: below it nothing is struck
    outlet_x_m: float
    lip_x_m: float


def time_shares(frames: list[Frame], straws: set[int], first_break_s: dict[int, float],
                time_step_s: float, reach: Reach, excluded_ids: set[int]
                ) -> dict[str, float] | None:
    """Percent of sphere-frames in each of :data:`ZONES`; None when no sphere was counted.

    ``ground`` is below the tips' lowest pass, whatever the radius; the others split the
    rest by the distance from the axis: inside the pin circle, between pins and tips (the
    blades' reach), beyond the tips (towards the housing, or in front of the rotor)."""
    counts = np.zeros(len(ZONES))
    excluded = np.array(sorted(excluded_ids), dtype=np.int64)
    ids = np.array(sorted(straws), dtype=np.int64)
    first = np.array([first_break_s.get(int(s), np.inf) for s in ids])
    for frame in frames:
        live = ids[first <= frame.step * time_step_s]
        if live.size == 0:
            continue
        m = np.isin(frame.mol, live) & ~np.isin(frame.ids, excluded)
        x, z = frame.pos[m, 0], frame.pos[m, 2]
        inside = (x > reach.outlet_x_m) & (x < reach.lip_x_m)
        ground = inside & (z < reach.ground_reach_z_m)
        above = inside & ~ground
        rho = np.hypot(x, z - reach.axis_z_m)
        counts += [np.sum(above & (rho < reach.pin_radius_m)),
                   np.sum(above & (rho >= reach.pin_radius_m) & (rho <= reach.tip_radius_m)),
                   np.sum(above & (rho > reach.tip_radius_m)), np.sum(ground)]
    total = counts.sum()
    if total == 0:
        return None
    return {z: float(100.0 * c / total) for z, c in zip(ZONES, counts, strict=True)}


PLACES = ("under_rotor", "thrown", "in_chamber", "ahead")


def unchopped_places(frame: Frame, pieces: list[tuple[NDArray[np.int64], float]],
                     reach: Reach) -> dict[str, float] | None:
    """Where the unchopped straw is at the end of the run: percent of the mass of the pieces
    longer than the qualifying length (``pieces``: each piece's atom ids and mass), by where
    its centre is in the final frame. None when there is no such piece.

    Why: R1's shortfall is this mass, and where it lies names what failed. ``under_rotor``
    is on the ground below the tips' lowest pass, between the outlet plane and the front
    lip: out of every blade's reach in still air, and what a rotor's updraft would lift
    (the ``air_drag`` switch's ``rotor_inflow_ratio``). ``thrown`` is behind the outlet
    plane (left the machine in one piece; so is a piece no longer in the run, which
    ``discharged_straw: removed`` takes out only behind it), ``in_chamber`` anywhere else
    inside, ``ahead`` in front of the lip (not yet in, or thrown out of the front)."""
    if frame.ids.size == 0:
        return None
    mass = dict.fromkeys(PLACES, 0.0)
    for ids, m in pieces:
        at = np.searchsorted(frame.ids, ids).clip(max=frame.ids.size - 1)
        at = at[frame.ids[at] == ids]
        if at.size == 0:  # taken out of the run, which it is only behind the machine
            mass["thrown"] += m
            continue
        x, _, z = frame.pos[at].mean(axis=0)
        if x <= reach.outlet_x_m:
            mass["thrown"] += m
        elif x >= reach.lip_x_m:
            mass["ahead"] += m
        elif z < reach.ground_reach_z_m:
            mass["under_rotor"] += m
        else:
            mass["in_chamber"] += m
    total = sum(mass.values())
    if total == 0:
        return None
    return {p: 100.0 * v / total for p, v in mass.items()}
