"""Central composite designs: a two-level cube, 2k axial points and centre points.

pydoe's ``ccdesign`` is not used for the assembly: it applies the orthogonal-*blocking*
alpha whenever "orthogonal" is asked for (even unblocked), sizes inscribed designs with that
same alpha, and its centre-point pair means "per block" only for the alpha formula. The
cube is a two-level grid (:mod:`solver.design.grids`); axial and centre points are built here.

Cube: the full 2^k factorial for k <= 4; for 5 <= k <= 8 the half fraction 2^(k-1) with
defining relation I = AB...K (its last factor is the product of the others), which is of
resolution k >= V, so every main effect and two-factor interaction of the quadratic model
stays estimable with half the cube runs. This is the usual choice (Myers, Montgomery &
Anderson-Cook; Design-Expert) when each run costs hours of simulation.

Standard order (as Design-Expert lists it): cube points in Yates order (first factor
changing fastest), then axial points (-alpha, +alpha for A, then B, ...), then centre
points; with two blocks, block 1 is the cube plus its centre points and block 2 the axial
points plus theirs; with three, the cube is split in two halves by a confounded high-order
interaction (blocks 1 and 2, each with half the cube's centre points) and block 3 is axial.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from solver.design.alpha import (
    orthogonal_alpha,
    orthogonal_blocking_alpha,
    practical_alpha,
    rotatable_alpha,
    spherical_alpha,
)
from solver.design.grids import full_grid
from solver.design.points import BasePoints, PointType, center_rows
from solver.errors import InputError
from solver.study.schema import AlphaRule, CcdPlacement

# Centre points for uniform precision (variance at the centre equal to that at distance 1),
# Box & Hunter (1957) as tabulated by Myers, Montgomery & Anderson-Cook; keyed by k for the
# cube this module uses (full for k <= 4, half fraction above).
CUSTOMARY_CENTER: dict[int, int] = {2: 5, 3: 6, 4: 7, 5: 6, 6: 9, 7: 14, 8: 20}

HALF_FRACTION_FROM = 5


def cube_points(k: int) -> tuple[NDArray[np.float64], str]:
    """The two-level cube in Yates order and a note saying which one it is."""
    if k < HALF_FRACTION_FROM:
        return full_grid(2, k), f"cube: full 2^{k} factorial ({2**k} runs)"
    base = full_grid(2, k - 1)
    last = np.prod(base, axis=1, keepdims=True)
    letters = "ABCDEFGHJ"[:k]
    gen = f"{letters[-1]} = {letters[:-1]}"
    return (
        np.hstack([base, last]),
        f"cube: half fraction 2^({k}-1) ({2 ** (k - 1)} runs), generator {gen}, "
        f"resolution {k}",
    )


CUBE_BLOCK_WORD: dict[int, str] = {3: "ABC", 4: "ABCD", 6: "ABC", 7: "ABCD", 8: "ABCD"}
"""The interaction confounded with blocks when the cube is run in two blocks (three blocks
with the axial one): the highest-order word that aliases no main effect or two-factor
interaction of the (fractional) cube. Box & Hunter (1957) and Montgomery's blocked CCD for
k = 3 (two cube blocks of 4 runs, ABC confounded); the half fraction of k = 5 (I = ABCDE)
has no such word (ABC = DE), so k = 5 is run in two blocks at most."""


def cube_blocks(cube: NDArray[np.float64], k: int) -> NDArray[np.int64]:
    """Block 1 or 2 of each cube point: the sign of the confounded word (- first)."""
    word = CUBE_BLOCK_WORD.get(k)
    if word is None:
        raise InputError(
            f"the cube of a {k}-factor central composite cannot be split into blocks without "
            "confounding a model term",
            field="design.blocks",
            hint="use blocks: 1 or 2 (cube and axial points)",
        )
    sign = np.prod(cube[:, [ord(c) - ord("A") for c in word]], axis=1)
    return np.where(sign < 0, 1, 2).astype(np.int64)


def axial_points(k: int, distance: float) -> NDArray[np.float64]:
    out = np.zeros((2 * k, k))
    for i in range(k):
        out[2 * i, i] = -distance
        out[2 * i + 1, i] = distance
    return out


def _split_centers(
    total: int | None, axial: int | None, k: int, blocks: int
) -> tuple[int, int, list[str]]:
    """(centre points with the cube, centre points with the axial points, notes)."""
    notes: list[str] = []
    if total is None:
        total = CUSTOMARY_CENTER[k]
        notes.append(f"center points: {total} (customary for uniform precision, k={k})")
    if blocks == 1:
        if axial is not None:
            notes.append("axial_center_points has no effect with blocks: 1 (all centre points "
                         "are in the one block)")
        return total, 0, notes
    if axial is None:
        axial = total // 2
    if axial > total:
        raise InputError(
            f"axial_center_points ({axial}) exceeds center_points ({total})",
            field="design.axial_center_points",
            hint="center_points is the total over both blocks",
        )
    notes.append(f"center points: {total - axial} in the factorial block, {axial} in the "
                 "axial block")
    return total - axial, axial, notes


def _alpha_value(
    rule: AlphaRule | float,
    k: int,
    n_cube: int,
    n_center_cube: int,
    n_center_axial: int,
    blocks: int,
) -> tuple[float, str]:
    if not isinstance(rule, AlphaRule):
        return float(rule), f"alpha {float(rule):.6g} (given)"
    if rule is AlphaRule.rotatable:
        return rotatable_alpha(n_cube), f"alpha {rotatable_alpha(n_cube):.6g} (rotatable)"
    if rule is AlphaRule.spherical:
        return spherical_alpha(k), f"alpha {spherical_alpha(k):.6g} (spherical, sqrt k)"
    if rule is AlphaRule.practical:
        return practical_alpha(k), f"alpha {practical_alpha(k):.6g} (practical, k^(1/4))"
    if blocks >= 2:
        a = orthogonal_blocking_alpha(n_cube, k, n_center_cube, n_center_axial)
        return a, f"alpha {a:.6g} (orthogonal blocking of the factorial and axial blocks)"
    a = orthogonal_alpha(n_cube, k, n_center_cube + n_center_axial)
    return a, f"alpha {a:.6g} (orthogonal quadratic terms)"


def central_composite(
    k: int,
    *,
    placement: CcdPlacement,
    alpha: AlphaRule | float,
    alpha_given: bool,
    center_points: int | None,
    axial_center_points: int | None,
    blocks: int,
) -> BasePoints:
    """One replicate of the CCD; ``alpha_given`` says whether the study set alpha itself.

    Circumscribed: cube at +/-1, axial points at +/-alpha. Inscribed: the same design
    divided by alpha, so the axial points sit at +/-1 (the factor limits) and the cube at
    +/-1/alpha. Face-centred: alpha = 1.
    """
    if k not in CUSTOMARY_CENTER:
        raise InputError(f"a central composite needs 2 to 8 factors, not {k}", field="factors")
    if blocks not in (1, 2, 3):
        raise InputError("a central composite has 1 block, 2 (cube and axial points) or 3 "
                         "(the cube in two halves)", field="design.blocks")
    cube, cube_note = cube_points(k)
    cube_block = cube_blocks(cube, k) if blocks == 3 else np.ones(len(cube), dtype=np.int64)
    n_cc, n_ca, notes = _split_centers(center_points, axial_center_points, k, min(blocks, 2))
    if blocks == 3:
        if n_cc % 2:
            raise InputError(
                f"{n_cc} centre points with the cube cannot be split evenly over its two "
                "blocks", field="design.center_points",
                hint="give an even number of centre points outside the axial block")
        notes.append(f"cube in two blocks of {len(cube) // 2} runs, "
                     f"{CUBE_BLOCK_WORD[k]} confounded with blocks; {n_cc // 2} centre "
                     "point(s) in each")
    notes.insert(0, cube_note)
    if placement is CcdPlacement.face_centred:
        if alpha_given and not (isinstance(alpha, AlphaRule) or abs(float(alpha) - 1) < 1e-12):
            raise InputError(
                f"a face-centred design has alpha 1, not {alpha}",
                field="design.alpha",
                hint="use placement: circumscribed for another axial distance",
            )
        if alpha_given and isinstance(alpha, AlphaRule):
            notes.append(f"alpha rule {alpha.value!r} ignored: face-centred means alpha 1")
        a, alpha_note = 1.0, "alpha 1 (face-centred)"
    else:
        a, alpha_note = _alpha_value(alpha, k, len(cube), n_cc, n_ca, blocks)
    notes.append(alpha_note)
    if placement is CcdPlacement.inscribed and a < 1:
        raise InputError(
            f"an inscribed design needs alpha >= 1, got {a:.6g}",
            field="design.alpha",
            hint="alpha < 1 would put the factorial points outside the factor limits",
        )
    if placement is CcdPlacement.circumscribed and a < 1:
        notes.append("alpha < 1: the axial points lie inside the factorial cube")
    if blocks >= 2:
        ortho = orthogonal_blocking_alpha(len(cube), k, n_cc, n_ca)
        if abs(a - ortho) > 1e-9:
            notes.append(
                f"blocks are not orthogonal to the quadratic terms (that needs alpha "
                f"{ortho:.6g} with these centre points)"
            )
    scale = 1.0 / a if placement is CcdPlacement.inscribed else 1.0
    ax_dist = 1.0 if placement is CcdPlacement.inscribed else a
    if placement is CcdPlacement.inscribed:
        notes.append(f"inscribed: axial points at +/-1, factorial points at +/-{scale:.6g}")
    if blocks == 3:
        parts: list[tuple[NDArray[np.float64], PointType, int]] = []
        for b in (1, 2):
            parts += [(cube[cube_block == b] * scale, "factorial", b),
                      (center_rows(n_cc // 2, k), "center", b)]
        parts += [(axial_points(k, ax_dist), "axial", 3), (center_rows(n_ca, k), "center", 3)]
    else:
        parts = [
            (cube * scale, "factorial", 1),
            (axial_points(k, ax_dist), "axial", blocks),
        ]
        if blocks == 1:
            parts.append((center_rows(n_cc, k), "center", 1))
        else:
            parts.insert(1, (center_rows(n_cc, k), "center", 1))
            parts.append((center_rows(n_ca, k), "center", 2))
    coded = np.vstack([p for p, _, _ in parts])
    kinds: tuple[PointType, ...] = tuple(t for p, t, _ in parts for _ in range(len(p)))
    block = np.concatenate([np.full(len(p), b, dtype=np.int64) for p, _, b in parts])
    return BasePoints(coded=coded, point_type=kinds, block=block, alpha=a, notes=tuple(notes))
