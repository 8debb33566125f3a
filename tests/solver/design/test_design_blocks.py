"""Blocked Box-Behnken designs and central composites in more than two blocks.

Published designs: Box & Behnken (1960), the four-factor design in three orthogonal blocks
(pairs AB + CD, AD + BC, AC + BD) and the five-factor design in two; Montgomery, Design and
Analysis of Experiments (Sec. 11.4.3, the three-factor CCD in three blocks): two half cubes
with ABC confounded, 2 centre points each, and the axial block with 2 centre points, alpha
1.633 for orthogonal blocking.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from numpy.typing import NDArray

from solver.design import build_design
from solver.errors import InputError
from solver.rsm.terms import model_matrix, model_terms
from solver.study import Study

MakeStudy = Callable[..., Study]


def _blocks_orthogonal_to_quadratic(coded: NDArray[np.float64], block: NDArray[np.int64]) -> float:
    """Largest |correlation| between a centred block indicator and a quadratic column."""
    m = model_matrix(coded, model_terms(coded.shape[1], "quadratic"))[:, 1:]
    m = m - m.mean(axis=0)
    worst = 0.0
    for b in np.unique(block):
        ind = (block == b).astype(float)
        ind -= ind.mean()
        worst = max(worst, float(np.max(np.abs(ind @ m))))
    return worst


@pytest.mark.parametrize(("k", "blocks", "runs"), [(4, 3, 27), (5, 2, 46)])
def test_box_behnken_in_orthogonal_blocks(
    make_study: MakeStudy, k: int, blocks: int, runs: int
) -> None:
    d = build_design(make_study(k, type="box_behnken", blocks=blocks, randomize=False))
    assert len(d.coded) == runs
    assert np.bincount(d.block)[1:].tolist() == [runs // blocks] * blocks
    assert _blocks_orthogonal_to_quadratic(d.coded, d.block) < 1e-12
    if k == 4:
        pairs = [{tuple(np.flatnonzero(r)) for r in d.coded[d.block == b] if r.any()}
                 for b in (1, 2, 3)]
        assert pairs == [{(0, 1), (2, 3)}, {(0, 3), (1, 2)}, {(0, 2), (1, 3)}]


def test_box_behnken_blocks_the_design_cannot_have_are_refused(make_study: MakeStudy) -> None:
    with pytest.raises(InputError, match="run in 1 or 3 block"):
        make_study(4, type="box_behnken", blocks=2)
    with pytest.raises(InputError, match="run in 1 block"):
        make_study(3, type="box_behnken", blocks=2)


def test_montgomery_ccd_in_three_blocks(make_study: MakeStudy) -> None:
    d = build_design(make_study(3, blocks=3, center_points=6, axial_center_points=2,
                                alpha="orthogonal", randomize=False))
    assert d.alpha == pytest.approx(1.633, abs=5e-4)
    assert np.bincount(d.block)[1:].tolist() == [6, 6, 8]
    for b in (1, 2):
        cube = d.coded[(d.block == b) & (np.abs(d.coded).sum(axis=1) > 0)]
        assert len(cube) == 4
        assert set(np.prod(cube, axis=1)) == {-1.0 if b == 1 else 1.0}  # ABC confounded
    assert _blocks_orthogonal_to_quadratic(d.coded, d.block) < 1e-12


def test_a_five_factor_ccd_cube_is_not_split(make_study: MakeStudy) -> None:
    with pytest.raises(InputError, match="cannot be split into blocks"):
        build_design(make_study(5, blocks=3))
