"""Fold-over of a two-level fraction: the runs again with signs switched, as a new block.

Switching every factor's sign (the full fold-over) turns a resolution III fraction into a
resolution IV one: every main effect is then clear of two-factor interactions. Switching
one factor's sign frees that factor's main effect and all its two-factor interactions
(Montgomery, *Design and Analysis of Experiments*, section 8.6). Centre runs are not
repeated; the fold-over's block separates any shift between the two halves from the
effects.
"""

from __future__ import annotations

import numpy as np

from solver.data.results import ResultsTable
from solver.design.augmentation import Augmentation, existing_blocks, qualities
from solver.design.curvature import is_center, is_corner
from solver.design.points import PointType, repeat_kind
from solver.design.quality import Region
from solver.errors import InputError
from solver.rsm.terms import model_terms
from solver.study.schema import Study


def fold_over(study: Study, table: ResultsTable, *, factor: str | None = None) -> Augmentation:
    x = np.asarray(table.coded, dtype=float)
    k = x.shape[1]
    centre, corner = is_center(x), is_corner(x)
    if not corner.any() or not np.all(centre | corner):
        raise InputError("a fold-over needs a two-level factorial (corners, optionally centre "
                         "points)", field="results", hint="use --to d-optimal")
    signs = -np.ones(k)
    what = "every factor's sign switched (full fold-over)"
    if factor is not None:
        names = [f.name for f in study.factors]
        if factor not in names:
            raise InputError(f"unknown factor {factor!r}", field="factor", hint=f"one of {names}")
        signs = np.ones(k)
        signs[names.index(factor)] = -1.0
        what = f"the sign of {factor} switched (single-factor fold-over)"
    added = x[corner] * signs
    ran = {tuple(r) for r in np.round(x[corner], 9)}
    if all(tuple(r) in ran for r in np.round(added, 9)):
        raise InputError("the fold-over repeats runs already made (the factorial is already "
                         "its own fold-over)", field="results",
                         hint="replicate instead, or use --to ccd or d-optimal")
    blocks = existing_blocks(table)
    block = int(blocks.max()) + 1
    kinds: tuple[PointType, ...] = repeat_kind("factorial", len(added))
    model = "2fi"
    before, after = qualities(x, added, model_terms(k, model), study.symbols(),
                              Region("cube", 1.0))
    notes = [f"fold-over: {len(added)} runs in block {block}, {what}"]
    if after.aliased:
        notes.append(f"still aliased in the 2FI model: {after.aliased}")
    return Augmentation("foldover", x, blocks, added, np.full(len(added), block, dtype=np.int64),
                        kinds, model, before, after, study, notes)
