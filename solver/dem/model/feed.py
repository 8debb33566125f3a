"""Straw feed: which stems enter when, and where each one starts.

In the machine frame the field moves backwards at the forward speed, so stems arrive at
stems/s = stem density x simulated width x forward speed. We lay them out as the *field
itself*: a stem released at time t into the inlet at pose P sits at time zero at
P + (v t, 0, 0), upstream. Placing stems without overlap in field coordinates is what makes
successive batches not overlap each other in the inlet either. Poses are random (seeded)
inside the inlet box.

LIGGGHTS 3.8 creates bonds only through ``read_data``. Parked (the presets' default,
``feed_insertion: parked``), every stem is in the first data file at its field pose lifted
clear above the machine, not integrated, and at its release time the deck moves its batch
down by (-v t, 0, -lift). Staged (opt-in, ``feed_insertion: staged``), each batch is its own
data file read in at its release step at pose P (``read_data add``, with bonds by our patch
0006).
Either way the deck then gives the batch the field's velocity and adds it to the integrated
group.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from solver.dem.geometry import Box
from solver.dem.model.plan import RunPlan
from solver.errors import InputError

MAX_ATTEMPTS = 400
"""Random poses tried per stem before the inlet is declared unable to hold the feed."""
GAP_FACTOR = 0.25
"""Extra clearance between stems at placement, as a fraction of the contact radius."""
LIFT_MARGIN_M = 0.05
"""Parked stems float this far above the top of the machine's domain."""


@dataclass(frozen=True)
class Batch:
    """Stems released together at one step."""

    index: int
    step: int
    time_s: float
    first_straw: int  # 1-based molecule id
    count: int

    @property
    def straw_ids(self) -> range:
        return range(self.first_straw, self.first_straw + self.count)


@dataclass(frozen=True)
class FeedPlan:
    """The release schedule and each stem's sphere centres at release (machine frame)."""

    batches: tuple[Batch, ...]
    release_positions: tuple[NDArray[np.float64], ...]  # per stem (n_spheres, 3), unwrapped
    release_time_s: NDArray[np.float64]  # per stem
    lift_m: float
    field_speed_m_s: float

    @property
    def straw_count(self) -> int:
        return len(self.release_positions)

    def parked_positions(self, straw: int) -> NDArray[np.float64]:
        """Sphere centres of 0-based stem ``straw`` at time zero: upstream and lifted."""
        shift = np.array([self.field_speed_m_s * self.release_time_s[straw], 0.0, self.lift_m])
        return self.release_positions[straw] + shift


def cumulative_stems(plan: RunPlan, t: float) -> float:
    """Expected stems fed by time t (the steady or the fluctuating feed)."""
    return plan.spec.physics.non_steady_feed.stems_by(plan.feed_rate_stems_s, t)


def schedule(plan: RunPlan) -> list[tuple[int, int]]:
    """(step, stems) of every non-empty batch. Batch k at k x interval carries the stems
    expected over [k, k+1) intervals, rounded so that the running total never drifts."""
    interval = plan.steps_for(plan.fidelity.release_interval_s)
    out: list[tuple[int, int]] = []
    done = 0
    for step in range(0, plan.steps, interval):
        t_next = min(step + interval, plan.steps) * plan.time_step_s
        due = math.floor(cumulative_stems(plan, t_next) + 0.5)
        if due > done:
            out.append((step, due - done))
            done = due
    return out


def _direction(rng: np.random.Generator, plan: RunPlan) -> NDArray[np.float64]:
    tilt_max = math.radians(plan.spec.feed.max_tilt_deg)
    if plan.spec.feed.mode == "standing":
        tilt = tilt_max * rng.random()
        az = 2.0 * math.pi * rng.random()
        return np.array([math.sin(tilt) * math.cos(az), math.sin(tilt) * math.sin(az),
                         math.cos(tilt)])
    yaw = math.pi * rng.random()
    pitch = tilt_max * (2.0 * rng.random() - 1.0)
    return np.array([math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw),
                     math.sin(pitch)])


def _candidate(rng: np.random.Generator, plan: RunPlan, inlet: Box,
               periodic: bool) -> NDArray[np.float64] | None:
    """Sphere centres of one random stem inside the inlet box, or None if it cannot fit."""
    chain = plan.chain
    r = chain.contact_radius
    d = _direction(rng, plan)
    rel = chain.positions((0.0, 0.0, 0.0), d)
    rel = rel - rel.mean(axis=0)
    lo = np.asarray(inlet.lo) + r - rel.min(axis=0)
    hi = np.asarray(inlet.hi) - r - rel.max(axis=0)
    if periodic:
        lo[1], hi[1] = inlet.lo[1], inlet.hi[1]
    if plan.spec.feed.mode == "standing":
        lo[2] = hi[2] = r + 0.001 - rel.min(axis=0)[2]  # bottom sphere just above the ground
        if lo[2] + rel.max(axis=0)[2] + r > inlet.hi[2] + chain.spacing:
            return None
    if np.any(hi < lo):
        return None
    centre = lo + (hi - lo) * rng.random(3)
    return rel + centre


def _clear(candidate: NDArray[np.float64], placed: list[NDArray[np.float64]],
           bounds: list[tuple[NDArray[np.float64], NDArray[np.float64]]],
           min_dist: float, width: float | None) -> bool:
    """No sphere of ``candidate`` closer than ``min_dist`` to any placed one (y periodic)."""
    c_lo, c_hi = candidate.min(axis=0) - min_dist, candidate.max(axis=0) + min_dist
    shifts = (0.0,) if width is None else (-width, 0.0, width)
    for other, (o_lo, o_hi) in zip(placed, bounds, strict=True):
        for s in shifts:
            off = np.array([0.0, s, 0.0])
            if np.any(o_hi + off < c_lo) or np.any(o_lo + off > c_hi):
                continue
            diff = candidate[:, None, :] - (other + off)[None, :, :]
            if np.min(np.einsum("ijk,ijk->ij", diff, diff)) < min_dist**2:
                return False
    return True


def plan_feed(plan: RunPlan, inlet: Box, domain_top_z: float) -> FeedPlan:
    """Schedule and place every stem of the run (deterministic for a given seed)."""
    rng = np.random.default_rng(plan.spec.seed)
    periodic = plan.geometry.ends == "periodic"
    width = plan.geometry.width_m if periodic else None
    v = plan.spec.forward_speed_m_s
    min_dist = 2.0 * plan.chain.contact_radius * (1.0 + GAP_FACTOR)
    batches: list[Batch] = []
    positions: list[NDArray[np.float64]] = []
    field: list[NDArray[np.float64]] = []
    bounds: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = []
    times: list[float] = []
    for index, (step, count) in enumerate(schedule(plan)):
        t = step * plan.time_step_s
        batches.append(Batch(index=index, step=step, time_s=t, first_straw=len(positions) + 1,
                             count=count))
        shift = np.array([v * t, 0.0, 0.0])
        for _ in range(count):
            for _attempt in range(MAX_ATTEMPTS):
                cand = _candidate(rng, plan, inlet, periodic)
                if cand is not None and _clear(cand + shift, field, bounds, min_dist, width):
                    break
            else:
                raise InputError(
                    f"cannot place {count} stems in the inlet at t = {t:.3g} s without "
                    "overlap: the feed is denser than the inlet can hold",
                    field="feed.stem_density_per_m2",
                    hint="lower the stem density or forward speed, or enlarge "
                    "geometry.inlet_length_m")
            positions.append(cand)
            field.append(cand + shift)
            bounds.append((field[-1].min(axis=0), field[-1].max(axis=0)))
            times.append(t)
    # a fixed lift (every release pose has z >= its radius > 0) keeps the box, hence the
    # deck, independent of where the random poses fell
    lift = domain_top_z + LIFT_MARGIN_M + plan.chain.contact_radius
    return FeedPlan(batches=tuple(batches), release_positions=tuple(positions),
                    release_time_s=np.asarray(times, dtype=float), lift_m=lift,
                    field_speed_m_s=v)
