"""From a study to its design: pick the family, replicate, code, snap and order the runs."""

from __future__ import annotations

import numpy as np

from solver.design.bbd import box_behnken
from solver.design.ccd import central_composite
from solver.design.coding import to_actual, to_coded
from solver.design.factorial import MAX_GRID_RUNS, three_level, two_level
from solver.design.fractional import fractional_factorial
from solver.design.matrix import DesignMatrix
from solver.design.points import BasePoints
from solver.design.randomize import run_order
from solver.design.snapping import snap_to_levels
from solver.design.space_filling import initial_points
from solver.errors import InputError
from solver.study.schema import DesignType, Study


def base_points(study: Study) -> BasePoints:
    """One replicate of the study's design in coded units, standard order."""
    d = study.design
    k = len(study.factors)
    if d.type is DesignType.none:
        raise InputError(
            "the study declares no standard design: its runs are those of the results table",
            field="design.type",
            hint="give design.type (central_composite, box_behnken, full_factorial) to get "
            "a run sheet",
        )
    if d.type is DesignType.central_composite:
        return central_composite(
            k,
            placement=d.placement,
            alpha=d.alpha,
            alpha_given="alpha" in d.model_fields_set,
            center_points=d.center_points,
            axial_center_points=d.axial_center_points,
            blocks=d.blocks,
        )
    if d.type is DesignType.box_behnken:
        return box_behnken(k, center_points=d.center_points, blocks=d.blocks)
    if d.type is DesignType.fractional_factorial:
        return fractional_factorial(study.symbols(), d.generators, center_points=d.center_points)
    if d.type is DesignType.adaptive:
        return initial_points(d.initial, k, seed=d.seed)
    if d.levels == 2:
        return two_level(k, center_points=d.center_points, blocks=d.blocks)
    return three_level(k, center_points=d.center_points, blocks=d.blocks)


def _refuse_overflow(actual: np.ndarray, study: Study) -> None:
    """Finite bounds can still give non-finite runs: ``high - low`` or an axial point
    beyond the range overflows a float (``-1e308`` to ``1e308``). Such a run could be
    neither simulated nor stored (PostgreSQL's JSON refuses ``Infinity`` and ``NaN``), so
    the study is refused here, before anything is written."""
    bad = ~np.isfinite(actual).all(axis=0)
    if bad.any():
        j = int(np.flatnonzero(bad)[0])
        f = study.factors[j]
        raise InputError(
            f"factor '{f.name}': low {f.low:g} to high {f.high:g} is too wide to compute "
            "with; its design points overflow a float",
            field=f"factors.{j}",
            hint="give the factor in a unit that keeps its range well below 1e300",
        )


def build_design(study: Study) -> DesignMatrix:
    """The study's full design: replicated, in actual units, with a seeded run order.

    Replicates repeat the whole design (standard orders continue 1..n*r, replicate 1 first).
    Blocks keep their design meaning across replicates; randomisation is within each block
    over all its replicated runs. Factors with fixed ``levels`` are snapped in actual units
    and their coded values recomputed, so coded and actual always describe the same runs.
    """
    base = base_points(study)
    d = study.design
    reps = d.replicates
    n_base = base.coded.shape[0]
    n = n_base * reps
    if n > MAX_GRID_RUNS:
        raise InputError(f"the design would have {n} runs", field="design.replicates")
    coded = np.tile(base.coded, (reps, 1))
    block = np.tile(base.block, reps)
    notes = list(base.notes)
    if reps > 1:
        notes.append(f"{reps} replicates of {n_base} runs")
    actual = to_actual(coded, study.factors)
    _refuse_overflow(actual, study)
    snapped, changed, snap_notes = snap_to_levels(actual, study.factors)
    if changed:
        coded = coded.copy()
        coded[:, changed] = to_coded(snapped, study.factors)[:, changed]
        actual = snapped
        notes.extend(snap_notes)
    order = run_order(block, seed=d.seed, randomize=d.randomize)
    notes.append(
        f"run order randomised within blocks, seed {d.seed}" if d.randomize
        else "run order = standard order (randomize: false)"
    )
    return DesignMatrix(
        factors=tuple(study.factors),
        coded=coded,
        actual=actual,
        std_order=np.arange(1, n + 1, dtype=np.int64),
        run_order=order,
        block=block.astype(np.int64),
        point_type=list(base.point_type) * reps,
        alpha=base.alpha,
        notes=notes,
        replicate=np.repeat(np.arange(1, reps + 1, dtype=np.int64), n_base),
    )


def coded_extent(study: Study) -> float:
    """Largest |coded| value any run of the study's design uses.

    Computed from the built design rather than from the alpha formula, so snapping to fixed
    levels and inscribed placement are accounted for by construction.
    """
    return float(np.max(np.abs(build_design(study).coded)))
