"""How many runs each batch of an investigation may queue, known before any is simulated.

A service runs an investigation as batches of runs (solver/discrepancy/replay.py), one
batch queued at a time, so what must fit in an owner's queue quota is the largest batch.
The batches follow from the request alone: the settings, held-out split, seeds and
candidates of the :class:`~solver.discrepancy.workflow.Plan`. Which of them are asked
depends on the simulated values (no signatures without a disagreement, a calibration only
for a named effect, the discriminating experiment only for a tie), so each batch is
counted as the most it can be. Points are counted with the replay's own
:func:`~solver.discrepancy.replay.points`, so equal simulations count once, as they are
stored once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from solver.discrepancy.discriminate import box_grid
from solver.discrepancy.measured import Measured
from solver.discrepancy.name import PAIR_POOL
from solver.discrepancy.replay import Point, points
from solver.discrepancy.workflow import Options, Plan
from solver.study.schema import Study

Step = Literal["baseline", "signatures", "calibration", "gap_after", "discriminating"]


@dataclass(frozen=True)
class Batch:
    """One batch the workflow may ask for: its step, the most runs it queues, and whether
    every investigation of the request asks it (the baseline) or only some."""

    step: Step
    runs: int
    certain: bool = False


def batches(study: Study, measured: Measured, plan: Plan, options: Options) -> list[Batch]:
    """Each batch the workflow may queue, in the order it would, at its largest."""
    seeds = plan.seeds
    train = measured.settings[plan.train]
    held = measured.settings[plan.held]
    base = set(points(measured.settings, {}, seeds))
    signatures: set[Point] = set()
    for c in plan.candidates:
        for s in c.trial_strengths:
            signatures.update(points(train, {c.name: s}, seeds))
    # a step simulates the training settings at one strength; the last one's strength is
    # the one kept (the best), so the gap after adds only the held-out settings
    step = len(set(points(train, {"_": 1.0}, seeds)))
    members = 2 if len(plan.candidates) > 1 else 1
    pairs = math.comb(min(PAIR_POOL, len(plan.candidates)), 2)
    grid = box_grid(study)
    out = [Batch("baseline", len(base), certain=True),
           Batch("signatures", len(signatures))]
    if options.calibration == "brent":  # a batch a step
        out += [Batch("calibration", step) for _ in range(members * options.calibration_runs)]
    else:  # a grid, then its parabola's vertex, per member
        rounds = [max(1, options.calibration_runs - 1), 1]
        out += [Batch("calibration", n * step) for _ in range(members) for n in rounds]
    out.append(Batch("gap_after", len(set(points(held, {"_": 1.0}, seeds)))
                     if held.size else 0))
    explanations = len(plan.candidates) + pairs
    out.append(Batch("discriminating",
                     len(set(points(grid, {}, seeds))) * (1 + explanations)))
    return [b for b in out if b.runs > 0]


def largest(found: list[Batch]) -> Batch:
    """The batch with the most runs (the first such, so the earliest step)."""
    return found[int(np.argmax([b.runs for b in found]))]


__all__ = ["Batch", "batches", "largest"]
