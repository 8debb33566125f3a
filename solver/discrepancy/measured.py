"""Measured data (field or bench trials) read and validated against a study.

One row a trial: each factor's setting in actual units and each response's measured value,
by the study's names (or the ``column`` the study maps them to), with an optional ``trial``
and ``replicate`` label. Rows at the same settings are replicates of one another; measured
points need not be design points. Anything else is refused with the field named, because a
silently ignored column (a typo in a response name) would make the comparison lie.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from solver.data.results import parse_number
from solver.errors import InputError
from solver.study.schema import Study

LABEL_COLUMNS = ("trial", "replicate")
"""Optional columns that label a row; they take no part in the comparison."""


@dataclass(frozen=True)
class Measured:
    """The trials, grouped by setting: ``settings[g]`` is one distinct setting (actual units)
    and ``values[r][g]`` the measured values of response r there (replicates, NaN-free)."""

    factors: tuple[str, ...]
    settings: NDArray[np.float64]  # (g, k) actual units, distinct rows
    values: dict[str, list[NDArray[np.float64]]]  # response -> per setting, the trials
    trials: list[list[str]]  # per setting, the trial labels of its rows

    @property
    def n_settings(self) -> int:
        return int(self.settings.shape[0])

    def responses(self) -> list[str]:
        return list(self.values)

    def means(self, response: str) -> NDArray[np.float64]:
        return np.array([float(np.mean(v)) if v.size else np.nan
                         for v in self.values[response]])

    def counts(self, response: str) -> NDArray[np.int64]:
        return np.array([v.size for v in self.values[response]], dtype=np.int64)

    def subset(self, groups: Sequence[int]) -> Measured:
        idx = list(groups)
        return Measured(self.factors, self.settings[idx],
                        {r: [v[i] for i in idx] for r, v in self.values.items()},
                        [self.trials[i] for i in idx])

    def setting(self, g: int) -> dict[str, float]:
        return {f: float(x) for f, x in zip(self.factors, self.settings[g], strict=True)}


def read_measured(path: str | Path, study: Study) -> Measured:
    """Read a measured CSV for ``study`` (see the module docstring)."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"no such file: {p}", field="measured")
    return measured_from_text(p.read_text(encoding="utf-8-sig"), study)


def measured_from_text(text: str, study: Study) -> Measured:
    """Parse CSV text (the CLI's file, the API's body or stored upload alike)."""
    reader = csv.DictReader(io.StringIO(text))
    header = [h.strip() for h in (reader.fieldnames or [])]
    rows = [{(k or "").strip(): v for k, v in row.items()} for row in reader]
    return measured_from_rows(header, rows, study)


def _column_for(names: Sequence[str], columns: Sequence[str], header: Sequence[str],
                kind: str) -> dict[str, str]:
    """Which header column holds each name: the study's name or its mapped column."""
    out: dict[str, str] = {}
    for name, column in zip(names, columns, strict=True):
        found = [c for c in dict.fromkeys((name, column)) if c in header]
        if len(found) > 1:
            raise InputError(f"{kind} {name} is given twice (columns {found})",
                             field=f"measured.{found[1]}")
        if found:
            out[name] = found[0]
    return out


def measured_from_rows(header: Sequence[str], rows: Sequence[Mapping[str, str | None]],
                       study: Study) -> Measured:
    """Validate parsed CSV rows against the study."""
    fcols = _column_for([f.name for f in study.factors],
                        [f.results_column for f in study.factors], header, "factor")
    rcols = _column_for([r.name for r in study.responses],
                        [r.results_column for r in study.responses], header, "response")
    missing = [f.name for f in study.factors if f.name not in fcols]
    if missing:
        raise InputError(f"no column for factor(s) {missing}; the table has {list(header)}",
                         field="measured", hint="one column per factor, by its name")
    known = set(fcols.values()) | set(rcols.values()) | set(LABEL_COLUMNS)
    unknown = [c for c in header if c not in known]
    if unknown:
        raise InputError(
            f"unknown column(s) {unknown}: neither a factor, a response of the study, "
            "trial nor replicate", field=f"measured.{unknown[0]}",
            hint=f"responses: {[r.name for r in study.responses]}")
    if not rcols:
        raise InputError("the table has no response column", field="measured",
                         hint=f"one of {[r.name for r in study.responses]}")
    if not rows:
        raise InputError("the table has no rows", field="measured")
    k = len(study.factors)
    actual = np.empty((len(rows), k))
    values = {name: np.empty(len(rows)) for name in rcols}
    labels: list[str] = []
    for i, row in enumerate(rows):
        line = i + 2
        labels.append(str(row.get("trial") or i + 1).strip())
        for j, f in enumerate(study.factors):
            col = fcols[f.name]
            x = _number(row.get(col), line, col, missing_ok=False)
            if not f.low - 1e-9 * abs(f.high - f.low) <= x <= f.high + 1e-9 * abs(f.high - f.low):
                raise InputError(
                    f"line {line}: {x:g} {f.unit} is outside the study's factor box "
                    f"{f.low:g}..{f.high:g}", field=f"measured.{col}",
                    hint="a simulation outside the box is an extrapolation; widen the factor")
            actual[i, j] = x
        for name, col in rcols.items():
            values[name][i] = _number(row.get(col), line, col, missing_ok=True)
    keys, inverse = np.unique(actual, axis=0, return_inverse=True)
    inverse = np.asarray(inverse).reshape(-1)
    grouped: dict[str, list[NDArray[np.float64]]] = {}
    for name, v in values.items():
        grouped[name] = [v[(inverse == g) & ~np.isnan(v)] for g in range(len(keys))]
        if not any(x.size for x in grouped[name]):
            raise InputError(f"no measured value of {name}", field=f"measured.{rcols[name]}")
    trials = [[labels[i] for i in np.flatnonzero(inverse == g)] for g in range(len(keys))]
    return Measured(tuple(f.name for f in study.factors), np.asarray(keys, dtype=float),
                    grouped, trials)


def _number(text: str | None, line: int, column: str, *, missing_ok: bool) -> float:
    try:
        return parse_number(text, line, column, allow_missing=missing_ok)
    except InputError as err:
        raise InputError(err.message, field=f"measured.{column}") from None
