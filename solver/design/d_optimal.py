"""D-optimal augmentation of runs already made, by coordinate exchange.

Given the runs made (fixed) and a model, choose N new runs in the factor box that maximise
det(X'X) of all runs together, the new runs forming a new block (the block's column is in X,
so the new runs must also estimate the shift between the two sets).

Each start picks N rows at random from a candidate set (the 3^k grid: corners, edge and face
centres, the centre; a seeded Latin hypercube with the corners for k > 7), then improves
them by coordinate exchange (Meyer & Nachtsheim 1995): each coordinate of each new run in
turn takes the candidate level (-1, 0, +1) that raises log det the most, until a full pass
changes nothing. The best of several seeded starts wins. A tiny ridge keeps log det finite
while the design is still singular, so a start from too few distinct runs can improve.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from solver.data.results import ResultsTable
from solver.design.augmentation import Augmentation, existing_blocks, qualities
from solver.design.points import classify_by_geometry
from solver.design.quality import Region
from solver.errors import InputError
from solver.rsm.fit import block_columns
from solver.rsm.terms import Term, model_matrix, model_terms
from solver.study.schema import Study

LEVELS = (-1.0, 0.0, 1.0)
_RIDGE = 1e-8
MAX_NEW_RUNS = 200


def candidate_set(k: int, *, seed: int) -> NDArray[np.float64]:
    if k <= 7:
        return np.array(list(itertools.product(LEVELS, repeat=k)), dtype=float)
    rng = np.random.default_rng(seed)
    corners = rng.choice([-1.0, 1.0], size=(1000, k))
    return np.vstack([np.zeros((1, k)), corners, np.round(rng.uniform(-1, 1, (2000, k)))])


def _logdet(x: NDArray[np.float64]) -> float:
    m = x.T @ x
    sign, val = np.linalg.slogdet(m + _RIDGE * np.eye(m.shape[0]))
    return float(val) if sign > 0 else -np.inf


def _rows(points: NDArray[np.float64], terms: Sequence[Term], blocks: NDArray[np.int64],
          levels: Sequence[int]) -> NDArray[np.float64]:
    m = model_matrix(points, terms)
    return np.column_stack([m, block_columns(blocks, levels, len(points))])


def coordinate_exchange(
    existing: NDArray[np.float64], existing_block: NDArray[np.int64], n_new: int,
    terms: Sequence[Term], *, new_block: int, starts: int = 8, seed: int = 1,
) -> tuple[NDArray[np.float64], float]:
    """(the N new runs, log det of the combined information matrix)."""
    k = existing.shape[1]
    blocks = np.concatenate([existing_block, np.full(n_new, new_block)]).astype(np.int64)
    levels = tuple(int(v) for v in np.unique(blocks))
    if len(levels) < 2:
        levels = ()
    cand = candidate_set(k, seed=seed)
    rng = np.random.default_rng(seed)
    best: tuple[NDArray[np.float64], float] | None = None
    for _ in range(starts):
        new = cand[rng.choice(len(cand), size=n_new, replace=n_new > len(cand))].copy()
        current = _logdet(_rows(np.vstack([existing, new]), terms, blocks, levels))
        improved = True
        while improved:
            improved = False
            for i in range(n_new):
                for j in range(k):
                    keep = new[i, j]
                    best_level, best_val = keep, current
                    for level in LEVELS:
                        if level == keep:
                            continue
                        new[i, j] = level
                        val = _logdet(_rows(np.vstack([existing, new]), terms, blocks, levels))
                        if val > best_val + 1e-10:
                            best_level, best_val = level, val
                    new[i, j] = best_level
                    if best_level != keep:
                        current, improved = best_val, True
        if best is None or current > best[1]:
            best = (new.copy(), current)
    assert best is not None
    return best


def d_optimal_augment(
    study: Study, table: ResultsTable, *, runs: int, model: str = "quadratic",
    seed: int = 1, starts: int = 8,
) -> Augmentation:
    x = np.asarray(table.coded, dtype=float)
    k = x.shape[1]
    try:
        terms = model_terms(k, model)
    except ValueError:
        raise InputError(f"unknown model {model!r}", field="model",
                         hint="linear, 2fi, quadratic or cubic") from None
    if not 1 <= runs <= MAX_NEW_RUNS:
        raise InputError(f"--runs must be 1 to {MAX_NEW_RUNS}, got {runs}", field="runs")
    blocks = existing_blocks(table)
    n_params = len(terms) + 1  # and the new block's effect
    rank = int(np.linalg.matrix_rank(model_matrix(x, terms)))  # what the runs made estimate
    if rank + runs < n_params:
        raise InputError(
            f"the {len(x)} runs made estimate {rank} of the {model} model's {len(terms)} "
            f"terms; {runs} new run(s) cannot estimate the rest and the new block "
            f"({n_params} coefficients in all)",
            field="runs", hint=f"ask for at least {n_params - rank} new runs",
        )
    block = int(blocks.max()) + 1
    new, logdet = coordinate_exchange(x, blocks, runs, terms, new_block=block, starts=starts,
                                      seed=seed)
    before, after = qualities(x, new, terms, study.symbols(), Region("cube", 1.0))
    notes = [
        f"D-optimal augmentation: {runs} runs in block {block} for the {model} model and the "
        f"block effect, by coordinate exchange over levels {list(LEVELS)} ({starts} starts, "
        f"seed {seed}); log det(X'X) = {logdet:.6g}",
    ]
    if after.aliased:
        notes.append(f"the combined design still aliases {after.aliased}: ask for more runs")
    return Augmentation("d-optimal", x, blocks, new, np.full(runs, block, dtype=np.int64),
                        classify_by_geometry(new), model, before, after, study, notes)
