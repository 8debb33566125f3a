"""A study's stored runs as the results table the solver reads: the one table the worker's
analysis and the API's confirmation fit on.

Runs that did not complete go into the table with empty responses, so the analysis says
which runs are missing rather than silently fitting fewer points. Only the design's runs
are in it: an investigation's runs simulate effects the study does not have.
"""

from __future__ import annotations

from collections.abc import Sequence

from solver.data.results import ResultsTable, results_from_rows
from solver.study import Study
from store.states import RunState
from store.tables import Run


def results_table(study: Study, runs: Sequence[Run]) -> ResultsTable:
    header = ["run", "block"]
    header += [f.results_column for f in study.factors]
    header += [r.results_column for r in study.responses]
    rows: list[dict[str, str]] = []
    # only the design's runs: an investigation's simulate effects the study does not have
    for run in sorted((r for r in runs if r.discrepancy_id is None), key=lambda r: r.run_no):
        row = {"run": str(run.run_no), "block": str(run.block)}
        for f in study.factors:
            row[f.results_column] = repr(float(run.factors[f.name]))
        done = run.state == RunState.completed.value and run.result is not None
        for r in study.responses:
            value = run.result.get(r.name) if done and run.result else None
            row[r.results_column] = "" if value is None else repr(float(value))
        rows.append(row)
    return results_from_rows(header, rows, study, source="service")
