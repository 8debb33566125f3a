"""Reading a results table (CSV) against a study.

The table holds one row per run with each factor's actual value and each response's
value. Rows with an empty response value are *missing* runs (not yet done, or failed): they
are kept and reported, and the fit goes ahead without them when the model stays estimable.
Everything else that is wrong (a missing column, text in a number column, a factor value
outside the range the study allows) is an :class:`InputError` naming row and column.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from solver.design.coding import to_coded
from solver.errors import InputError
from solver.study.schema import Study
from solver.textfiles import csv_table, read_text

_MISSING = {"", "na", "nan", "n/a", "missing", "failed"}


@dataclass(frozen=True)
class ResultsTable:
    """Factor settings and responses of the runs, aligned row by row."""

    run_ids: list[str]
    actual: NDArray[np.float64]  # (n, k), actual units
    coded: NDArray[np.float64]  # (n, k)
    responses: dict[str, NDArray[np.float64]]  # name -> (n,), NaN where missing
    blocks: NDArray[np.int64] | None = None  # (n,) block number per run, when the table has one
    source: str = ""
    notes: list[str] = field(default_factory=list)

    def observed(self, response: str) -> NDArray[np.bool_]:
        """Mask of runs that have a value for ``response``."""
        return ~np.isnan(self.responses[response])

    def missing_runs(self, response: str) -> list[str]:
        mask = ~self.observed(response)
        return [rid for rid, m in zip(self.run_ids, mask, strict=True) if m]


def _allowed_coded_extent(study: Study) -> float:
    """How far outside [-1, 1] a run may lie: axial points of a circumscribed CCD, or levels
    snapped to a factor's fixed levels, take a design there."""
    from solver.design import coded_extent  # local import: the design imports this module

    return max(1.0, coded_extent(study))


def read_results(path: str | Path, study: Study) -> ResultsTable:
    """Read ``path`` (CSV with a header row) for ``study``."""
    p = Path(path)
    header, rows = csv_table(read_text(p, "results"), "results")
    return results_from_rows(header, rows, study, source=str(p))


def results_from_rows(
    header: Sequence[str], rows: Sequence[Mapping[str, str]], study: Study, *, source: str = ""
) -> ResultsTable:
    """Validate parsed CSV rows; shared by the CLI and the API's upload."""
    needed = [f.results_column for f in study.factors] + [r.results_column for r in study.responses]
    absent = [c for c in needed if c not in header]
    if absent:
        raise InputError(
            f"missing column(s) {absent}; the table has {header}",
            field="results",
            hint="set 'column:' on the factor or response in the study to map a column",
        )
    if not rows:
        raise InputError("the table has no rows", field="results")
    id_col = next((c for c in ("run", "run_id", "std", "id") if c in header), None)
    k = len(study.factors)
    actual = np.empty((len(rows), k))
    resp = {r.name: np.empty(len(rows)) for r in study.responses}
    run_ids: list[str] = []
    for i, row in enumerate(rows):
        line = i + 2  # header is line 1
        run_ids.append(str(row[id_col]).strip() if id_col else str(i + 1))
        for j, f in enumerate(study.factors):
            actual[i, j] = parse_number(
                row[f.results_column], line, f.results_column, allow_missing=False
            )
        for r in study.responses:
            resp[r.name][i] = parse_number(
                row[r.results_column], line, r.results_column, allow_missing=True
            )
    blocks = None
    if "block" in header:
        blocks = np.array(
            [
                int(parse_number(row["block"], i + 2, "block", allow_missing=False))
                for i, row in enumerate(rows)
            ]
        )
    coded = to_coded(actual, study.factors)
    extent = _allowed_coded_extent(study) + 1e-6
    for j, f in enumerate(study.factors):
        worst = int(np.argmax(np.abs(coded[:, j])))
        if abs(coded[worst, j]) > extent:
            raise InputError(
                f"line {worst + 2}: {actual[worst, j]:g} {f.unit} is outside the study's range "
                f"{f.low:g}..{f.high:g}",
                field=f"results.{f.results_column}",
            )
    return ResultsTable(
        run_ids=run_ids, actual=actual, coded=coded, responses=resp, blocks=blocks, source=source
    )


def parse_number(text: str | None, line: int, column: str, *, allow_missing: bool) -> float:
    s = (text or "").strip()
    if s.lower() in _MISSING:
        if allow_missing:
            return math.nan
        raise InputError(f"line {line}: empty value", field=f"results.{column}")
    try:
        v = float(s)
    except ValueError:
        raise InputError(f"line {line}: {s!r} is not a number", field=f"results.{column}") from None
    if not math.isfinite(v):  # "inf", "1e999": a value, but not one to fit (NaN is missing)
        if allow_missing and math.isnan(v):
            return math.nan
        raise InputError(f"line {line}: {s!r} is not a finite number", field=f"results.{column}")
    return v
