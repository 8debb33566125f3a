"""Measured data with an effect hidden in it, made from the synthetic backend.

The tests and bench/discrepancy.py need "field trials" whose truth is known but not told to
the workflow: the synthetic model with some effects on (one, two, none, or one the library
does not declare), at random settings in the factor box, with Gaussian measurement noise and
replicates. The output is the measured CSV a user would write, so the workflow reads it
through the same validation as theirs.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from solver.backends.synthetic import SyntheticBackend
from solver.design.coding import to_actual
from solver.study.schema import Study


def with_effects(study: Study, extra: Mapping[str, Mapping[str, Any]]) -> SyntheticBackend:
    """The study's synthetic model with further effects declared (out-of-library truth)."""
    sim = dict(study.simulation or {})
    sim["effects"] = {**dict(sim.get("effects", {})), **extra}  # type: ignore[call-overload]
    return SyntheticBackend.from_study(study.model_copy(update={"simulation": sim}))


def random_settings(study: Study, n: int, rng: np.random.Generator) -> NDArray[np.float64]:
    coded = rng.uniform(-1.0, 1.0, size=(n, len(study.factors)))
    return np.asarray(to_actual(coded, study.factors), dtype=float)


def trials_csv(study: Study, truth: SyntheticBackend, settings: NDArray[np.float64],
               effects: Mapping[str, float], noise_sd: Mapping[str, float], replicates: int,
               rng: np.random.Generator, *, by_column: bool = False) -> str:
    """CSV text: ``replicates`` noisy trials of the truth at each setting, headed by the
    study's names (or, ``by_column``, by the results columns the study maps them to)."""
    mean = truth.mean(settings, effects)
    buf = io.StringIO()
    w = csv.writer(buf)
    responses = {r.name: r for r in study.responses}
    w.writerow(["trial", *[f.results_column if by_column else f.name for f in study.factors],
                *[responses[r].results_column if by_column else r for r in mean]])
    t = 0
    for i, row in enumerate(settings):
        for _ in range(replicates):
            t += 1
            w.writerow([t, *[f"{x:.6g}" for x in row],
                        *[f"{mean[r][i] + rng.normal(0.0, noise_sd[r]):.6g}" for r in mean]])
    return buf.getvalue()
