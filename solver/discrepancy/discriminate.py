"""The discriminating experiment: where to measure next to tell tied candidates apart.

Each tied candidate, at its fitted strength, predicts a change at any setting; the settings
where two candidates' predictions differ most, in units of one new trial's noise, are where
one more measurement separates them best. Searched over a grid of the factor box
(three levels per factor up to four factors, two levels and the centre beyond).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from solver.design.coding import to_actual
from solver.discrepancy.noise import Noise
from solver.discrepancy.simulator import EffectSimulator, simulate_many
from solver.study.schema import Study


def box_grid(study: Study) -> NDArray[np.float64]:
    k = len(study.factors)
    levels = (-1.0, 0.0, 1.0) if k <= 4 else (-1.0, 1.0)
    coded = np.array(list(itertools.product(levels, repeat=k)), dtype=float)
    if k > 4:
        coded = np.vstack([coded, np.zeros((1, k))])
    return np.asarray(to_actual(coded, study.factors), dtype=float)


def discriminating_experiment(study: Study, sim: EffectSimulator,
                              explanations: Mapping[str, Mapping[str, float]],
                              noise: Mapping[str, Noise], seeds: Sequence[int]
                              ) -> dict[str, Any]:
    """The grid setting with the largest standardised difference between any two tied
    explanations' predictions (name -> effects with their fitted strengths), with each
    one's predicted change there."""
    grid = box_grid(study)
    base, *preds = simulate_many(sim, [(grid, {}, seeds)] + [
        (grid, effects, seeds) for effects in explanations.values()])
    pred = dict(zip(explanations, preds, strict=True))
    names = list(explanations)
    best: tuple[float, int, str, str] = (-1.0, 0, names[0], names[-1])
    for a, b in itertools.combinations(names, 2):
        z2 = np.zeros(grid.shape[0])
        for r, nz in noise.items():
            da = pred[a][r].mean(axis=1) - pred[b][r].mean(axis=1)
            z2 += da ** 2 / nz.sd ** 2
        i = int(np.argmax(z2))
        if z2[i] > best[0]:
            best = (float(z2[i]), i, a, b)
    sep, i, a, b = best
    return {
        "settings": {f.name: float(grid[i, j]) for j, f in enumerate(study.factors)},
        "between": [a, b],
        "separation_sd": math.sqrt(sep),
        "predicted_change": {
            name: {r: float(pred[name][r][i].mean() - base[r][i].mean()) for r in noise}
            for name in names},
    }
