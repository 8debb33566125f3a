"""Which column of a results table holds which factor, response, block or run id.

One rule for every column: names are compared case- and spacing-insensitively (case folded,
spaces and underscores removed), so ``Block``, ``BLOCK`` and `` block`` are the block column
and ``Rotor Speed`` is ``rotor_speed``. A table whose header has two columns that match one
name is refused, naming both: picking either would be a guess, and a wrong guess gives a
fit that looks fine. (Before this rule only the exact name ``block`` was read, and a column
called ``Block`` was ignored without a word: the fit came out unblocked.)
"""

from __future__ import annotations

import re
from collections.abc import Sequence

from solver.errors import InputError

_SPACING = re.compile(r"[\s_]+")

BLOCK_COLUMN = "block"
RUN_ID_COLUMNS = ("run", "run_id", "std", "id")  # the first present names the runs


def column_key(name: str) -> str:
    """The form two column names are compared in."""
    return _SPACING.sub("", name).casefold()


def find_column(header: Sequence[str], wanted: str, *, field: str = "results") -> str | None:
    """The header entry that matches ``wanted`` by :func:`column_key`, or None.

    Two matching entries are an :class:`InputError`: the table is ambiguous.
    """
    key = column_key(wanted)
    hits = [h for h in header if column_key(h) == key]
    if len(hits) > 1:
        raise InputError(
            f"columns {hits} all match {wanted!r} (names are compared ignoring case and "
            "spacing); the table is ambiguous",
            field=field,
            hint="rename or remove all but one of them",
        )
    return hits[0] if hits else None


def match_columns(header: Sequence[str], wanted: Sequence[str]) -> dict[str, str]:
    """``wanted`` name -> header column, for names that must all be present and distinct."""
    found: dict[str, str] = {}
    absent: list[str] = []
    for w in wanted:
        col = find_column(header, w)
        if col is None:
            absent.append(w)
        else:
            found[w] = col
    if absent:
        raise InputError(
            f"missing column(s) {absent}; the table has {list(header)}",
            field="results",
            hint="set 'column:' on the factor or response in the study to map a column "
            "(names are compared ignoring case and spacing)",
        )
    by_col: dict[str, list[str]] = {}
    for w, col in found.items():
        by_col.setdefault(col, []).append(w)
    shared = {col: ws for col, ws in by_col.items() if len(ws) > 1}
    if shared:
        col, ws = next(iter(shared.items()))
        raise InputError(
            f"column {col!r} would hold {ws} at once",
            field="results",
            hint="give each factor and response its own column ('column:' in the study)",
        )
    return found


def run_id_column(header: Sequence[str]) -> str | None:
    """The column naming the runs: the first of :data:`RUN_ID_COLUMNS` present."""
    for name in RUN_ID_COLUMNS:
        col = find_column(header, name)
        if col is not None:
            return col
    return None
