"""The results table against the design the study declares.

A study says how its runs were placed (a Box-Behnken with 5 centre points, a CCD in 2
blocks); the table says what was run. Where the two disagree, the analysis would otherwise
go ahead on an assumption nobody checked. Disagreements that change the fitted model are
errors: the study declares blocks and the table has none, or a different number of them (the
fit would silently be unblocked, or blocked differently). The others are notes the analysis
reports as ``design_mismatch`` warnings, because the fit itself only uses the table: a
different number of centre runs, runs that are not points of the design (augmented or
historical runs), design points with no run.

A study without a standard design (``design.type: none``) declares nothing to compare with.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from solver.errors import DemdoeError, InputError
from solver.study.schema import Study

if TYPE_CHECKING:
    from solver.data.results import ResultsTable

POINT_TOLERANCE = 1e-3
"""Coded distance (max-norm) within which a run is at a design point: actual values in a
table are rounded (an axial speed of 2268.18 rpm for alpha 1.68179 around 2000 +/- 200)."""

_SHOWN = 8  # lines named in a note before "..."


def _lines(rows: NDArray[np.int64]) -> str:
    shown = ", ".join(str(int(i) + 2) for i in rows[:_SHOWN])
    return shown + (", ..." if len(rows) > _SHOWN else "")


def check_blocks(study: Study, table: ResultsTable, block_column: str | None) -> None:
    """The declared number of blocks must be the table's."""
    declared = study.design.blocks
    present = len(table.block_labels) if table.blocks is not None else 0
    if declared > 1 and table.blocks is None:
        raise InputError(
            f"the study declares {declared} blocks but the table has no block column",
            field="results",
            hint="add a 'block' column naming each run's block (any labels), or set "
            "design.blocks: 1 if the runs were not blocked",
        )
    if table.blocks is not None and present != declared and not (declared == 1 == present):
        labels = ", ".join(table.block_labels)
        raise InputError(
            f"the study declares {declared} block(s) but the table's column {block_column!r} "
            f"has {present} ({labels})",
            field=f"results.{block_column}",
            hint=f"set design.blocks: {present} in the study, or correct the column",
        )


def check_against_design(
    study: Study, table: ResultsTable, *, block_column: str | None
) -> list[str]:
    """Raise on a disagreement that changes the fit; return notes on the others."""
    if not study.design.is_standard:
        return []
    check_blocks(study, table, block_column)
    from solver.design import build_design  # local: the design package is heavier

    try:
        design = build_design(study)
    except DemdoeError:
        return []  # the study's own validation reports why its design cannot be built
    name = study.design.type.value
    x, d = np.asarray(table.coded, dtype=float), design.coded
    notes: list[str] = []
    centre_runs = int(np.sum(np.max(np.abs(x), axis=1) < POINT_TOLERANCE))
    centre_design = int(np.sum(np.max(np.abs(d), axis=1) < POINT_TOLERANCE))
    if centre_runs != centre_design:
        notes.append(
            f"the table has {centre_runs} centre run(s), the declared {name} design "
            f"{centre_design}")
    dist = np.max(np.abs(x[:, None, :] - d[None, :, :]), axis=2)  # (runs, design points)
    near = dist < POINT_TOLERANCE
    off = np.flatnonzero(~near.any(axis=1)).astype(np.int64)
    if off.size:
        notes.append(
            f"{off.size} run(s) are not points of the declared {name} design (line(s) "
            f"{_lines(off)})")
    non_centre = np.max(np.abs(d), axis=1) >= POINT_TOLERANCE
    absent = int(np.sum(~near.any(axis=0) & non_centre))
    if absent:
        notes.append(
            f"{absent} of the declared {name} design's {len(d)} points have no run in the "
            "table")
    notes.extend(_block_membership(table, design.block, near & non_centre[None, :], name))
    return notes


def _block_membership(
    table: ResultsTable, design_block: NDArray[np.int64], near: NDArray[np.bool_], name: str
) -> list[str]:
    """The table's blocks must group the runs as the design's do (the axial points of a CCD
    in their own block): a table block holding points of two design blocks, or two table
    blocks sharing one, says the blocks were labelled differently from the design."""
    if table.blocks is None or len(table.block_labels) < 2:
        return []
    owners: dict[int, set[int]] = {}
    for run, hits in enumerate(near):
        if hits.any():
            owners.setdefault(int(table.blocks[run]), set()).update(
                int(b) for b in design_block[hits])
    notes = [f"the table's block {table.block_label(b)!r} holds points of the declared {name} "
             f"design's blocks {sorted(ds)}" for b, ds in sorted(owners.items()) if len(ds) > 1]
    firsts = [min(ds) for ds in owners.values() if len(ds) == 1]
    if len(firsts) != len(set(firsts)):
        notes.append(f"two of the table's blocks hold points of one block of the declared {name} "
                     "design")
    return notes
