"""Plain-JSON conversion for the analysis contract.

The JSON the CLI prints and the API returns must be the same and must load in any language:
numpy scalars become Python floats and ints, NaN and infinities become ``null`` (JSON has no
NaN), tuples become lists.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np


def num(value: Any) -> float | None:
    """A finite float, or None for NaN, infinities and None."""
    if value is None:
        return None
    v = float(value)
    return v if math.isfinite(v) else None


def plain(value: Any, *, strict: bool = True) -> Any:
    """Recursively turn numpy and dataclass values into JSON-ready Python values.

    ``strict``: a value of any other type is an error; otherwise it is kept as it is.
    """
    if value is None or isinstance(value, str | bool):
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return num(value)
    if isinstance(value, np.ndarray):
        return [plain(v, strict=strict) for v in value.tolist()]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: plain(getattr(value, f.name), strict=strict)
                for f in dataclasses.fields(value)}
    if isinstance(value, Mapping):
        return {str(k): plain(v, strict=strict) for k, v in value.items()}
    if isinstance(value, list | tuple) or (strict and isinstance(value, Iterable)):
        return [plain(v, strict=strict) for v in value]
    if strict:
        raise TypeError(f"cannot convert {type(value).__name__} to JSON")
    return value


def json_safe(value: Any) -> Any:
    """:func:`plain` that keeps values of other types: NaN and infinities become ``None``
    (JSON, and PostgreSQL's json type, have no NaN). The one JSON cleaner of the project:
    the analysis contract, the service's stored results, the calibration's figures."""
    return plain(value, strict=False)


def rows_as_dicts(rows: Iterable[Any]) -> list[dict[str, Any]]:
    return [plain(r) for r in rows]
