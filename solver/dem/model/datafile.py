"""The LIGGGHTS data files: the stems of the run with their bonds, parked or by batch.

Format of ``atom_style hybrid granular bond`` (docs/liggghts-build.md): ``id type x y z
diameter density molecule``; the molecule id is the stem number, which is how dumps and
post-processing know which straw a sphere belongs to. Atom ids run stem after stem, so the
spheres of stem s (1-based) are ids (s-1) n + 1 ... s n, and bond b of stem s joins spheres
b and b+1 along the stem; post-processing rebuilds the bond list from that rule.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from solver.dem.geometry import Box
from solver.dem.model.feed import Batch, FeedPlan
from solver.dem.model.plan import RunPlan

STRAW_TYPE = 1
ATOM_TYPES = 3  # straw, steel, ground (meshes carry types 2 and 3)
BOX_MARGIN_M = 0.05


@dataclass(frozen=True)
class SimulationBox:
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]


def simulation_box(plan: RunPlan, feed: FeedPlan, domain: Box, inlet: Box) -> SimulationBox:
    """The machine's domain, grown forward and upward to hold the parked field.

    Sized from the inlet, the field speed and the run time (the farthest a parked stem can
    be), not from the random poses, so a feed switch or seed does not move the box walls.
    """
    lo = list(domain.lo)
    hi = list(domain.hi)
    r = plan.chain.contact_radius
    reach = inlet.hi[0] + feed.field_speed_m_s * plan.simulated_time_s
    hi[0] = max(hi[0], reach + r + BOX_MARGIN_M)
    hi[2] = max(hi[2], inlet.hi[2] + plan.chain.length + feed.lift_m + r + BOX_MARGIN_M)
    for s in range(feed.straw_count):  # cannot happen by construction; fail loudly if so
        p = feed.parked_positions(s)
        if p[:, 0].max() > hi[0] or p[:, 2].max() > hi[2]:
            raise ValueError(f"parked stem {s + 1} outside the box")
    if plan.geometry.ends == "periodic":
        lo[1], hi[1] = 0.0, plan.geometry.width_m
    return SimulationBox(lo=(lo[0], lo[1], lo[2]), hi=(hi[0], hi[1], hi[2]))


def atom_id(plan: RunPlan, straw: int, sphere: int) -> int:
    """1-based LIGGGHTS atom id of 0-based ``sphere`` of 1-based ``straw``."""
    return (straw - 1) * plan.chain.sphere_count + sphere + 1


FEED_DIR = "feed"
"""Staged insertion: one data file per release batch, read into the run at its step."""


def batch_file(batch: Batch) -> str:
    """The data file of ``batch`` (relative to the run directory) under staged insertion."""
    return f"{FEED_DIR}/batch_{batch.index:04d}.data"


def first_parked(feed: FeedPlan) -> bool:
    """Staged insertion keeps the first batch in the first data file (LIGGGHTS 3.8 cannot
    run a granular system without atoms, and the first batch may be due after step 0, e.g.
    at a low forward speed): at its release pose when it is due at step 0, else parked and
    moved down at its step as the parked deck does."""
    return feed.batches[0].step > 0


def _header(title: str, atoms: int, bonds: int, box: SimulationBox,
            extra_bonds: int = 0) -> list[str]:
    lines = [title, "", f"{atoms} atoms", f"{ATOM_TYPES} atom types", f"{bonds} bonds",
             "1 bond types"]
    if extra_bonds:
        lines.append(f"{extra_bonds} extra bond per atom")
    return [
        *lines,
        "",
        f"{box.lo[0]:.9g} {box.hi[0]:.9g} xlo xhi",
        f"{box.lo[1]:.9g} {box.hi[1]:.9g} ylo yhi",
        f"{box.lo[2]:.9g} {box.hi[2]:.9g} zlo zhi",
        "",
        "Atoms",
        "",
    ]


def _body(plan: RunPlan, feed: FeedPlan, straws: range, parked: bool) -> list[str]:
    """Atoms and Bonds of 1-based stems ``straws``: parked (upstream and lifted) or at
    their release pose; coordinates wrapped into a periodic slice."""
    n = plan.chain.sphere_count
    diameter = 2.0 * plan.chain.contact_radius
    density = plan.chain.density()
    periodic = plan.geometry.ends == "periodic"
    width = plan.geometry.width_m
    lines: list[str] = []
    for s in straws:
        pos = feed.parked_positions(s - 1) if parked else feed.release_positions[s - 1]
        if periodic:
            pos = pos.copy()
            pos[:, 1] = np.mod(pos[:, 1], width)
        for i, (x, y, z) in enumerate(pos):
            lines.append(f"{atom_id(plan, s, i)} {STRAW_TYPE} {x:.9g} {y:.9g} {z:.9g} "
                         f"{diameter:.9g} {density:.9g} {s}")
    lines += ["", "Bonds", ""]
    for s in straws:
        for i in range(n - 1):
            lines.append(f"{(s - 1) * (n - 1) + i + 1} 1 {atom_id(plan, s, i)} "
                         f"{atom_id(plan, s, i + 1)}")
    return lines


def _write(path: Path, lines: list[str]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n", encoding="ascii")


def write_data_file(path: Path, plan: RunPlan, feed: FeedPlan, box: SimulationBox) -> Path:
    """Write the run's data file(s); returns the one the deck reads first.

    Parked (``feed_insertion: parked``): every stem in ``path``, at its parked pose. Staged:
    ``path`` holds the first batch (:func:`first_parked`), and each later batch's stems are
    in their own file (:func:`batch_file`) at their release pose, which the deck reads with
    ``read_data add`` at the batch's step (our patch 0006 lets an added file carry bonds)."""
    n = plan.chain.sphere_count
    if plan.fidelity.feed_insertion == "parked":
        count = feed.straw_count
        _write(path, _header("demdoe straw chopper: stems parked upstream of the inlet, "
                             "released by the deck", count * n, count * (n - 1), box)
               + _body(plan, feed, range(1, count + 1), parked=True))
        return path
    first = feed.batches[0]
    _write(path, _header("demdoe straw chopper: the first release batch; the others are added "
                         "by the deck", first.count * n, first.count * (n - 1), box)
           + _body(plan, feed, first.straw_ids, parked=first_parked(feed)))
    for batch in feed.batches[1:]:
        _write(path.parent / batch_file(batch),
               _header(f"demdoe straw chopper: release batch {batch.index} at t = "
                       f"{batch.time_s:.9g} s", batch.count * n, batch.count * (n - 1), box)
               + _body(plan, feed, batch.straw_ids, parked=False))
    return path
