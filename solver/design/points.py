"""One replicate of a design in coded units, before coding, replication and run order.

Each design family (central composite, Box-Behnken, factorial) produces this same small
record, so replication, snapping to fixed levels and randomisation are written once in
:mod:`solver.design.build` instead of once per family.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

PointType = Literal["factorial", "axial", "edge", "center", "space_filling"]


@dataclass(frozen=True)
class BasePoints:
    """Coded points of one replicate in standard order, with their block and kind."""

    coded: NDArray[np.float64]  # (n, k)
    point_type: tuple[PointType, ...]
    block: NDArray[np.int64]  # (n,), 1-based
    alpha: float | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        n = self.coded.shape[0]
        if len(self.point_type) != n or self.block.shape != (n,):
            raise ValueError("coded, point_type and block must describe the same runs")


def repeat_kind(kind: PointType, n: int) -> tuple[PointType, ...]:
    return (kind,) * n


def center_rows(n: int, k: int) -> NDArray[np.float64]:
    return np.zeros((n, k))


def classify_by_geometry(coded: NDArray[np.float64]) -> tuple[PointType, ...]:
    """Name the points of a 3-level grid by how many factors sit off their centre.

    All factors off centre is a corner ("factorial"), one is a face centre ("axial", as in a
    face-centred CCD), none is the centre; anything in between lies on an edge or a
    lower-dimensional face ("edge", as Box-Behnken points do).
    """
    off = np.count_nonzero(np.abs(coded) > 1e-12, axis=1)
    k = coded.shape[1]
    out: list[PointType] = []
    for m in off:
        if m == 0:
            out.append("center")
        elif m == k:
            out.append("factorial")
        elif m == 1:
            out.append("axial")
        else:
            out.append("edge")
    return tuple(out)
