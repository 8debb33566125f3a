"""Box-Behnken designs for 3 to 7 factors.

The points are Box & Behnken's (1960) published designs: a 2^2 factorial in every pair of
factors for k = 3, 4, 5 (12, 24, 40 runs; :mod:`solver.design.grids`); from pydoe's
``bbdesign`` (without its centre points) for k = 6 the partially balanced incomplete
block design with six blocks of three factors (48 runs); for k = 7 the balanced incomplete
block design with seven blocks of three factors, each pair of factors together in exactly one
block (56 runs). tests/solver/design/test_bbd.py checks them against the published tables.

Centre points are added here because the count is the user's choice; the default is Box &
Behnken's: 3 for k = 3 and 4, 6 for k = 5 to 7. Within each block of the incomplete-block
design the 2^m factorial is put in Yates order (first factor fastest), as Design-Expert lists
it; pydoe lists the last factor fastest.
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import NDArray

from solver.design.grids import pair_factorials
from solver.design.points import BasePoints, PointType, center_rows, repeat_kind
from solver.errors import InputError

CUSTOMARY_CENTER: dict[int, int] = {3: 3, 4: 3, 5: 6, 6: 6, 7: 6}


def _yates_within_blocks(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Reorder rows so each run of equal support (one incomplete block) is in Yates order."""
    support = [tuple(np.flatnonzero(row != 0)) for row in points]
    out: list[NDArray[np.float64]] = []
    start = 0
    while start < len(points):
        stop = start
        while stop < len(points) and support[stop] == support[start]:
            stop += 1
        block = points[start:stop]
        keys = [tuple(row[::-1]) for row in block]
        out.append(block[sorted(range(len(block)), key=keys.__getitem__)])
        start = stop
    return np.vstack(out)


@functools.cache
def box_behnken_points(k: int) -> NDArray[np.float64]:
    """The published design without centre points, in standard order; read-only.

    Kept per ``k`` (it depends on nothing else): the Yates reordering row by row was about
    a tenth of an API preview's CPU, and a preview built it twice (the design and its
    quality region; docs/service.md, Load)."""
    if k not in CUSTOMARY_CENTER:
        raise InputError(f"Box-Behnken designs here cover 3 to 7 factors, not {k}",
                         field="factors")
    if k <= 5:
        raw = pair_factorials(k)
    else:
        from pydoe import bbdesign  # local: pydoe imports scipy.stats (start-up time)

        raw = np.asarray(bbdesign(k, center=0), dtype=float)
    points = _yates_within_blocks(raw)
    points.setflags(write=False)
    return points


ORTHOGONAL_BLOCKS: dict[int, tuple[tuple[tuple[int, int], ...], ...]] = {
    4: (((0, 1), (2, 3)), ((0, 3), (1, 2)), ((0, 2), (1, 3))),
    5: (((0, 1), (1, 2), (2, 3), (3, 4), (0, 4)), ((0, 2), (2, 4), (1, 4), (1, 3), (0, 3))),
}
"""Box & Behnken's (1960) orthogonal blocking: the factor pairs whose 2^2 factorials form
each block. k = 4 in three blocks of two disjoint pairs (AB + CD, AD + BC, AC + BD); k = 5
in two blocks of five pairs in which every factor appears twice. Every factor has the same
sum of squares in every block, so with equal centre points per block the blocks are
orthogonal to the whole quadratic model."""


def allowed_blocks(k: int) -> tuple[int, ...]:
    """Block counts a k-factor Box-Behnken design can be run in here."""
    return (1, len(ORTHOGONAL_BLOCKS[k])) if k in ORTHOGONAL_BLOCKS else (1,)


def _pair_blocks(pts: NDArray[np.float64], k: int) -> NDArray[np.int64]:
    groups = ORTHOGONAL_BLOCKS[k]
    block = np.empty(len(pts), dtype=np.int64)
    for i, row in enumerate(pts):
        pair = tuple(int(j) for j in np.flatnonzero(row != 0))
        block[i] = next(b + 1 for b, g in enumerate(groups) if pair in g)
    return block


def box_behnken(k: int, *, center_points: int | None, blocks: int = 1) -> BasePoints:
    pts = box_behnken_points(k)
    notes = [f"Box-Behnken (1960) design for {k} factors: {len(pts)} edge points"]
    if blocks not in allowed_blocks(k):
        raise InputError(
            f"a {k}-factor Box-Behnken design is run in {' or '.join(map(str, allowed_blocks(k)))}"
            f" block(s) here, not {blocks}",
            field="design.blocks",
            hint="Box & Behnken's orthogonal blocks: 3 for four factors, 2 for five",
        )
    if center_points is None:
        center_points = CUSTOMARY_CENTER[k]
        notes.append(f"center points: {center_points} (Box & Behnken's number for k={k})")
    if blocks == 1:
        coded = np.vstack([pts, center_rows(center_points, k)])
        kinds: tuple[PointType, ...] = (
            repeat_kind("edge", len(pts)) + repeat_kind("center", center_points)
        )
        block = np.ones(len(coded), dtype=np.int64)
    else:
        if center_points % blocks:
            raise InputError(
                f"{center_points} centre points cannot be split evenly over {blocks} blocks",
                field="design.center_points",
                hint=f"a multiple of {blocks} keeps the blocks orthogonal to the model")
        edge_block = _pair_blocks(pts, k)
        per = center_points // blocks
        rows, kinds, labels = [], (), []
        for b in range(1, blocks + 1):
            mine = pts[edge_block == b]
            rows += [mine, center_rows(per, k)]
            kinds += repeat_kind("edge", len(mine)) + repeat_kind("center", per)
            labels += [b] * (len(mine) + per)
        coded = np.vstack(rows)
        block = np.array(labels, dtype=np.int64)
        notes.append(f"{blocks} orthogonal blocks (Box & Behnken), {per} centre point(s) each")
    return BasePoints(
        coded=coded,
        point_type=kinds,
        block=block,
        alpha=None,
        notes=tuple(notes),
    )
