"""The final report of an adaptive study: the familiar tables as well as the optimum.

The runs of an adaptive study are not a classical design, but they still support the
quadratic response surface (once there are enough of them), so the analysis is the one every
study gets (:mod:`solver.pipeline`: fit, ANOVA, diagnostics, desirability optimum), with the
model order fixed to quadratic when the study leaves it to ``auto`` (the fit summary's
sequential tests assume a classical design), plus what the loop decided and why it stopped.
"""

from __future__ import annotations

from typing import Any

from solver import pipeline
from solver.adaptive.loop import Decision
from solver.data.results import ResultsTable
from solver.study.schema import ModelOrder, Study


def analysis_study(study: Study) -> Study:
    """The study as the final analysis sees it: quadratic unless an order is asked for."""
    if study.model.order is not ModelOrder.auto:
        return study
    return study.model_copy(update={"model": study.model.model_copy(
        update={"order": ModelOrder.quadratic})})


def adaptive_section(study: Study, decision: Decision, n_runs: int) -> dict[str, Any]:
    """Why the loop stopped (or that it would go on), the GP's optimum and its history."""
    return {
        "stopped": decision.reason if decision.action == "stop" else None,
        "message": decision.message,
        "runs": n_runs, "budget": study.design.budget, "acquisition": decision.acquisition,
        "gp_optimum": None if decision.optimum is None else decision.optimum.to_dict(),
        "checkpoints": [c.to_dict() for c in decision.checkpoints],
    }


def final_report(study: Study, table: ResultsTable, decision: Decision) -> dict[str, Any]:
    """``demdoe optimize --json``'s document for all runs, with an ``adaptive`` section."""
    doc = pipeline.analyze_and_optimize(analysis_study(study), table)
    doc["adaptive"] = adaptive_section(study, decision, len(table.run_ids))
    return doc
