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

from solver.data.blocks import code_blocks
from solver.data.columns import BLOCK_COLUMN, find_column, match_columns, run_id_column
from solver.data.design_check import check_against_design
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
    notes: list[str] = field(default_factory=list)  # disagreements with the declared design
    block_labels: tuple[str, ...] = ()  # the table's label of block number i + 1

    def block_label(self, number: int) -> str:
        """How the table names block ``number`` (the number itself when it had no labels)."""
        if 1 <= number <= len(self.block_labels):
            return self.block_labels[number - 1]
        return str(number)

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

    if not study.design.is_standard:
        return 1.0
    return max(1.0, coded_extent(study))


def read_results(path: str | Path, study: Study) -> ResultsTable:
    """Read ``path`` (CSV with a header row) for ``study``."""
    p = Path(path)
    header, rows = csv_table(read_text(p, "results"), "results")
    return results_from_rows(header, rows, study, source=str(p))


def results_from_rows(
    header: Sequence[str], rows: Sequence[Mapping[str, str]], study: Study, *, source: str = ""
) -> ResultsTable:
    """Validate parsed CSV rows; shared by the CLI and the API's upload.

    Columns are found by one rule (:mod:`solver.data.columns`); the table is then compared
    with the study's declared design (:mod:`solver.data.design_check`): disagreements that
    would change the fit are errors, the others notes that the analysis reports.
    """
    wanted = [f.results_column for f in study.factors] + [r.results_column for r in study.responses]
    cols = match_columns(header, wanted)
    if not rows:
        raise InputError("the table has no rows", field="results")
    id_col = run_id_column(header)
    block_col = find_column(header, BLOCK_COLUMN)
    k = len(study.factors)
    actual = np.empty((len(rows), k))
    resp = {r.name: np.empty(len(rows)) for r in study.responses}
    run_ids: list[str] = []
    for i, row in enumerate(rows):
        line = i + 2  # header is line 1
        run_ids.append(str(row[id_col]).strip() if id_col else str(i + 1))
        for j, f in enumerate(study.factors):
            c = cols[f.results_column]
            actual[i, j] = parse_number(row[c], line, c, allow_missing=False)
        for r in study.responses:
            c = cols[r.results_column]
            resp[r.name][i] = parse_number(row[c], line, c, allow_missing=True)
    blocks = None
    labels: tuple[str, ...] = ()
    if block_col is not None:
        blocks, labels = code_blocks([row[block_col] for row in rows], column=block_col)
    coded = to_coded(actual, study.factors)
    _check_extent(study, actual, coded, cols)
    table = ResultsTable(
        run_ids=run_ids, actual=actual, coded=coded, responses=resp, blocks=blocks,
        source=source, block_labels=labels,
    )
    table.notes.extend(check_against_design(study, table, block_column=block_col))
    return table


def _with_unit(value: float, unit: str) -> str:
    return f"{value:g} {unit}" if unit else f"{value:g}"


def _check_extent(
    study: Study, actual: NDArray[np.float64], coded: NDArray[np.float64], cols: Mapping[str, str]
) -> None:
    """Every run inside the region the design may use, named by the limit that applies:
    the factor's low..high, or the axial reach +/-alpha of a circumscribed design."""
    reach = _allowed_coded_extent(study)
    for j, f in enumerate(study.factors):
        worst = int(np.argmax(np.abs(coded[:, j])))
        if abs(coded[worst, j]) <= reach + 1e-6:
            continue
        value = _with_unit(float(actual[worst, j]), f.unit)
        if reach > 1.0 + 1e-9:
            lo, hi = f.center - reach * f.half_range, f.center + reach * f.half_range
            limit = (f"the design's axial reach {lo:.6g}..{_with_unit(hi, f.unit)} (coded "
                     f"+/-{reach:.6g} around {f.low:g}..{f.high:g})")
        else:
            limit = f"the study's range {f.low:g}..{_with_unit(f.high, f.unit)}"
        raise InputError(
            f"line {worst + 2}: {value} is outside {limit}",
            field=f"results.{cols[f.results_column]}",
            hint="widen the factor's low/high in the study if the run is meant to be there",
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
