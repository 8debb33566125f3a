"""Two- and three-level full factorial designs.

The grids come from :mod:`solver.design.grids` (two or three levels), reordered or
recoded to Yates order with coded levels -1, 0, +1. Two-level designs can be split into two
blocks by confounding the highest-order interaction AB...K, the one effect a factorial
study can most afford to lose; block 1 holds the all-low run, as in Montgomery's tables.
"""

from __future__ import annotations

import numpy as np

from solver.design.grids import full_grid
from solver.design.points import (
    BasePoints,
    PointType,
    center_rows,
    classify_by_geometry,
    repeat_kind,
)
from solver.errors import InputError

MAX_GRID_RUNS = 6561  # 3^8: beyond this a full factorial is never the sensible design


def two_level(k: int, *, center_points: int | None, blocks: int) -> BasePoints:
    """2^k factorial; centre points (default none) are split over the blocks."""
    if 2**k > MAX_GRID_RUNS:
        raise InputError(f"a 2^{k} factorial has {2**k} runs", field="design.type",
                         hint="use a central composite or Box-Behnken design")
    if blocks not in (1, 2):
        raise InputError(
            f"a two-level factorial is blocked here in 1 or 2 blocks, not {blocks}",
            field="design.blocks",
        )
    cube = full_grid(2, k)
    notes = [f"two-level full factorial 2^{k} ({2**k} runs)"]
    if center_points is None:
        center_points = 0
        notes.append("no center points: curvature cannot be detected (set center_points)")
    if blocks == 1:
        coded = np.vstack([cube, center_rows(center_points, k)])
        block = np.ones(len(coded), dtype=np.int64)
        kinds: tuple[PointType, ...] = (
            repeat_kind("factorial", len(cube)) + repeat_kind("center", center_points)
        )
    else:
        if k < 2:
            raise InputError("blocking needs at least 2 factors", field="design.blocks")
        word = np.prod(cube, axis=1)
        first = word == (-1.0) ** k  # the block holding the all-low run
        c1 = center_points - center_points // 2
        c2 = center_points // 2
        coded = np.vstack(
            [cube[first], center_rows(c1, k), cube[~first], center_rows(c2, k)]
        )
        n_half = len(cube) // 2
        block = np.concatenate(
            [np.full(n_half + c1, 1), np.full(n_half + c2, 2)]
        ).astype(np.int64)
        kinds = (
            repeat_kind("factorial", n_half) + repeat_kind("center", c1)
            + repeat_kind("factorial", n_half) + repeat_kind("center", c2)
        )
        letters = "ABCDEFGHJKL"[:k]
        notes.append(f"2 blocks: interaction {letters} is confounded with blocks")
    return BasePoints(coded=coded, point_type=kinds, block=block, notes=tuple(notes))


def three_level(k: int, *, center_points: int | None, blocks: int) -> BasePoints:
    """3^k grid; ``center_points`` counts all centre runs, the grid's own included."""
    if 3**k > MAX_GRID_RUNS:
        raise InputError(f"a 3^{k} factorial has {3**k} runs", field="design.levels",
                         hint="use a Box-Behnken or central composite design")
    if blocks != 1:
        raise InputError("three-level factorials are not blocked here", field="design.blocks",
                         hint="use blocks: 1")
    grid = full_grid(3, k)  # first factor fastest
    notes = [f"three-level full factorial 3^{k} ({3**k} runs)"]
    extra = 0
    if center_points is not None:
        if center_points < 1:
            raise InputError(
                "a 3-level factorial contains its centre point; center_points must be >= 1",
                field="design.center_points",
            )
        extra = center_points - 1
        notes.append(f"center points: {center_points} in total (the grid's own included)")
    coded = np.vstack([grid, center_rows(extra, k)])
    return BasePoints(
        coded=coded,
        point_type=classify_by_geometry(coded),
        block=np.ones(len(coded), dtype=np.int64),
        notes=tuple(notes),
    )
