"""Step 1 against the study's own results: measured data vs the fitted response surface.

With ``--results`` the study's simulated (or published) runs are analysed as usual
(solver/pipeline.py: the study's model, its ANOVA and all) and each measured setting is
compared with the surface's mean prediction there. The surface's standard error of the mean
(residual degrees of freedom of the fit) takes the place of the seed scatter, so the test
is the same misfit test as against fresh simulations, needing no run at all. This is
detection only: the surface has no physics switches to name anything with.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from solver.data.results import ResultsTable
from solver.design.coding import to_coded
from solver.discrepancy.detect import detect
from solver.discrepancy.measured import Measured
from solver.discrepancy.noise import Noise
from solver.discrepancy.residuals import ResponseResiduals
from solver.study.schema import Study


def detect_against_results(study: Study, measured: Measured, table: ResultsTable,
                           noise: dict[str, Noise]) -> dict[str, Any]:
    """The ``detected`` block of the measured data against the results' surfaces."""
    return detect(study, measured, surface_residuals(study, measured, table, noise))


def detect_only(study: Study, measured: Measured, table: ResultsTable,
                noise: dict[str, Noise]) -> dict[str, Any]:
    """The whole document when the study has no simulator to switch effects in: step 1
    against the results' surfaces, the gap there, nothing named (``no_simulator``)."""
    from solver.discrepancy.detect import significant
    from solver.discrepancy.gap import gap
    from solver.discrepancy.workflow import SCHEMA

    res = surface_residuals(study, measured, table, noise)
    detected = detect(study, measured, res)
    settings = [measured.setting(g) for g in range(measured.n_settings)]
    return {"schema": SCHEMA, "study": study.name, "baseline": "results",
            "detected": detected, "significant": significant(detected), "verdict": "none",
            "reason": "no_simulator", "effect": None, "candidates": [],
            "ambiguous_between": [], "calibrated": {}, "calibration": None,
            "noise": {r: n.as_dict() for r, n in noise.items()},
            "seed_scatter": {r: x.seeds.as_dict() for r, x in res.items()}, "seeds": 0,
            "training": settings, "heldout": [], "gap_on": "training",
            "discriminating_experiment": None, "unexplained": None,
            "gap_before": gap(measured, res), "gap_after": None, "simulations": 0}


def surface_residuals(study: Study, measured: Measured, table: ResultsTable,
                      noise: dict[str, Noise]) -> dict[str, ResponseResiduals]:
    """Measured means against the surfaces fitted to ``table`` (the study's model)."""
    from solver import pipeline  # the analysis stack loads on demand

    analysis = pipeline.analyze(study, table)
    models = {m.name: m for m in analysis.models()}
    res: dict[str, ResponseResiduals] = {}
    for name in measured.responses():
        if name not in models:
            continue
        model = models[name]
        counts = measured.counts(name)
        groups = np.flatnonzero(counts > 0)
        coded = to_coded(measured.settings[groups], study.factors)
        pred = model.predict(coded)
        if model.transform.kind == "none":
            se = model.standard_error(coded)
        else:  # the SE is on the fitted scale: take the one-sigma interval's half-width
            lo, hi = model.interval(coded, kind="confidence", confidence=0.6827)
            se = (hi - lo) / 2.0
        m = noise[name]
        a = m.sd ** 2 / counts[groups]
        b = np.asarray(se, dtype=float) ** 2
        df_fit = float(model.fit.ls.df_resid)
        den = float(np.sum(a)) ** 2 / m.df + float(np.sum(b)) ** 2 / df_fit
        df = float(np.sum(a + b) ** 2 / den) if den > 0 else math.inf
        means = measured.means(name)[groups]
        res[name] = ResponseResiduals(
            name, groups, means, counts[groups], pred, means - pred, a + b, df, m,
            Noise(math.sqrt(float(np.mean(b))), df_fit, "surface"))
    return res
