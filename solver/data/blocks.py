"""Block labels as users write them (``1``, ``2``, ``B1``, ``day 3``) -> block numbers.

The fit works on block numbers 1..m; the labels are kept so that reports name the blocks as
the table did. Numeric labels are ordered by value (``2`` before ``10``); other labels in
natural order (``B2`` before ``B10``), so the order does not depend on which run came first.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from solver.errors import InputError

_DIGITS = re.compile(r"(\d+)")


def _number(label: str) -> float | None:
    try:
        return float(label)
    except ValueError:
        return None


def _natural_key(label: str) -> tuple[tuple[int, int | str], ...]:
    return tuple((0, int(p)) if p.isdigit() else (1, p.casefold())
                 for p in _DIGITS.split(label) if p)


def _clean(label: str) -> str:
    """``1.0`` and ``1`` are one block; shown as ``1``."""
    v = _number(label)
    if v is not None and v.is_integer():
        return str(int(v))
    return label


def code_blocks(
    cells: Sequence[str | None], *, column: str
) -> tuple[NDArray[np.int64], tuple[str, ...]]:
    """(block number per run, 1-based; the label of block number i + 1)."""
    labels: list[str] = []
    for i, cell in enumerate(cells):
        s = " ".join((cell or "").split())
        if not s:
            raise InputError(f"line {i + 2}: empty block", field=f"results.{column}",
                             hint="every run needs its block")
        labels.append(_clean(s))
    distinct = sorted(set(labels), key=_natural_key)
    numbers = [_number(v) for v in distinct]
    if all(n is not None for n in numbers):
        distinct = [v for _, v in sorted(zip(numbers, distinct, strict=True))]
    index = {v: i + 1 for i, v in enumerate(distinct)}
    return np.array([index[v] for v in labels], dtype=np.int64), tuple(distinct)
