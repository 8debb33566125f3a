"""One entry point from a study and its fitted models to an optimum.

The CLI, the API and the report call this and nothing deeper, so the method named in the
study (``optimizer.method``) is the only switch, and validation (models match the responses,
constraints meet the box, some goal exists) happens once, before any search runs.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from solver.errors import InputError
from solver.optimize.constraints import to_coded_constraints
from solver.optimize.models import ResponseModels
from solver.optimize.result import OptimizationResult
from solver.optimize.search import desirability_search
from solver.optimize.surrogate import Surrogate
from solver.study.schema import Study


def optimize_study(
    study: Study,
    surrogates: Sequence[Surrogate],
    observed_ranges: Mapping[str, tuple[float, float]],
    design_points: ArrayLike | None = None,
) -> OptimizationResult:
    """Optimise the study's responses with the method its optimizer block names.

    ``surrogates``: one fitted model per response, in the study's order. ``observed_ranges``:
    response name -> (min, max) of the data, the default desirability limits.
    ``design_points``: the runs' factor settings in coded units (n, k), as
    ``ResultsTable.coded`` holds them: extra starts for the multi-start search (points outside
    the box, like CCD axial runs, are clipped onto it).
    """
    models = ResponseModels.from_study(study, surrogates, observed_ranges)
    opt = study.optimizer
    constraints = to_coded_constraints(opt.constraints, study.factors)
    if opt.method == "nsga2":
        from solver.optimize.nsga2 import run_nsga2  # local: pymoo costs start-up time

        out = run_nsga2(
            models, constraints, population=opt.population, generations=opt.generations,
            seed=opt.seed, rule=opt.compromise, weights=opt.compromise_weights, top=opt.top,
        )
        return OptimizationResult(
            method="nsga2", optimum=out.solutions[0], solutions=out.solutions,
            pareto=out.pareto, compromise_rule=opt.compromise.value, warnings=out.warnings,
        )
    coded = None
    if design_points is not None:
        coded = np.atleast_2d(np.asarray(design_points, dtype=float))
        if coded.shape[1] != len(study.factors) or not np.all(np.isfinite(coded)):
            raise InputError(
                f"design points need {len(study.factors)} finite columns (the factors, coded "
                f"units), got shape {coded.shape}",
                field="design_points",
            )
    found = desirability_search(
        models, constraints, starts=opt.starts, seed=opt.seed, top=opt.top, design_points=coded,
    )
    return OptimizationResult(
        method="desirability", optimum=found.solutions[0], solutions=found.solutions,
        warnings=found.warnings,
    )
