"""Completing a two-level factorial with centre points to a central composite design.

The classic second stage of a sequential study (Box & Wilson 1951; Montgomery, *Design and
Analysis of Experiments*, section 11.4): when the centre points show curvature, add 2k axial
points at distance alpha and more centre points, run them as a second block, and fit the
quadratic model to both blocks with the block in the ANOVA. With alpha chosen for orthogonal
blocking (:func:`solver.design.alpha.orthogonal_blocking_alpha`) the block effect does not
bias any model coefficient.

The cube must be the one this project's CCD uses (the full 2^k for k <= 4, the half fraction
I = AB...K above), so the combined runs are exactly a two-block CCD and the returned study
describes them: re-reading the results with it accepts the axial runs and the analysis
knows which terms the design estimates.
"""

from __future__ import annotations

import numpy as np

from solver.data.results import ResultsTable
from solver.design.alpha import orthogonal_blocking_alpha, rotatable_alpha
from solver.design.augmentation import Augmentation, existing_blocks, qualities
from solver.design.ccd import axial_points, cube_points
from solver.design.curvature import is_center, is_corner
from solver.design.points import PointType, repeat_kind
from solver.design.quality import Region
from solver.errors import InputError
from solver.rsm.terms import model_terms
from solver.study.schema import CcdPlacement, DesignType, Study


def _alpha(rule: str | float, n_cube: int, k: int, n_cf: int, n_ca: int) -> tuple[float, str]:
    if isinstance(rule, float):
        return rule, f"alpha {rule:.6g} (given)"
    if rule == "orthogonal":
        a = orthogonal_blocking_alpha(n_cube, k, n_cf, n_ca)
        return a, f"alpha {a:.6g} (orthogonal blocking: the block is orthogonal to the model)"
    if rule == "rotatable":
        return rotatable_alpha(n_cube), f"alpha {rotatable_alpha(n_cube):.6g} (rotatable)"
    if rule == "face":
        return 1.0, "alpha 1 (face-centred: the axial runs stay inside the factor box)"
    raise InputError(f"unknown alpha rule {rule!r}", field="alpha",
                     hint="orthogonal, rotatable, face or a number")


def complete_to_ccd(
    study: Study, table: ResultsTable, *, alpha: str | float = "orthogonal",
    axial_center_points: int | None = None,
) -> Augmentation:
    """Axial points (and centre points) completing the table's factorial to a CCD."""
    x = np.asarray(table.coded, dtype=float)
    k = x.shape[1]
    if not 2 <= k <= 8:
        raise InputError(f"a central composite needs 2 to 8 factors, the study has {k}",
                         field="factors")
    centre, corner = is_center(x), is_corner(x)
    if not np.all(centre | corner):
        raise InputError("completion to a CCD needs a two-level factorial with centre points: "
                         f"{int((~(centre | corner)).sum())} run(s) are neither a corner nor "
                         "the centre", field="results", hint="use --to d-optimal")
    cube, cube_note = cube_points(k)
    ran = {tuple(np.sign(r).astype(int)) for r in x[corner]}
    wanted = {tuple(r.astype(int)) for r in cube}
    if ran != wanted or int(corner.sum()) != len(cube):
        raise InputError(
            f"the factorial runs are not the CCD's cube ({cube_note}), each run once",
            field="results",
            hint="fold the fraction over first, or use --to d-optimal",
        )
    blocks = existing_blocks(table)
    if len(np.unique(blocks)) > 1:
        raise InputError("the factorial is already blocked; completion adds one axial block "
                         "to a one-block factorial", field="results.block")
    n_cf = int(centre.sum())
    n_ca = n_cf if axial_center_points is None else axial_center_points
    if n_ca < 0:
        raise InputError("axial centre points must not be negative", field="axial_center_points")
    a, alpha_note = _alpha(alpha, len(cube), k, n_cf, n_ca)
    added = np.vstack([axial_points(k, a), np.zeros((n_ca, k))])
    kinds: tuple[PointType, ...] = repeat_kind("axial", 2 * k) + repeat_kind("center", n_ca)
    block = int(blocks.max()) + 1
    added_block = np.full(len(added), block, dtype=np.int64)
    design = study.design.model_dump(exclude_unset=True)
    for key in ("generators", "levels"):
        design.pop(key, None)
    design.update(type=DesignType.central_composite.value, blocks=2,
                  center_points=n_cf + n_ca, axial_center_points=n_ca, alpha=a,
                  placement=CcdPlacement.circumscribed.value)
    new_study = type(study).model_validate({**study.model_dump(exclude_unset=True),
                                            "design": design})
    radius = max(a, float(np.sqrt(k)))
    region = Region("sphere", radius) if a > 1 else Region("cube", 1.0)
    terms = model_terms(k, "quadratic")
    before, after = qualities(x, added, terms, study.symbols(), region)
    notes = [
        f"central composite completion: {2 * k} axial points and {n_ca} centre point(s) in "
        f"block {block}, after the {len(x)} runs of the factorial ({n_cf} centre)",
        alpha_note,
    ]
    if alpha != "orthogonal":
        ortho = orthogonal_blocking_alpha(len(cube), k, n_cf, n_ca)
        notes.append(f"the blocks are not orthogonal to the quadratic model (that needs alpha "
                     f"{ortho:.6g} with these centre points)")
    return Augmentation("ccd", x, blocks, added, added_block, kinds, "quadratic", before,
                        after, new_study, notes)
