"""What an augmentation returns: the runs already made, the runs to add, and how good the
combined design is for the model it is meant to support.

The added runs go into a new block (sequential runs are made later, perhaps after a change
of build or mesh, and the block effect keeps that shift out of the model terms); the
combined design becomes a :class:`DesignMatrix` whose run sheet lists the runs already made
first, with their results, and the new runs after them in a seeded random order.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from solver.data.results import ResultsTable
from solver.design.coding import to_actual
from solver.design.matrix import DesignMatrix
from solver.design.points import PointType, classify_by_geometry
from solver.design.quality import DesignQuality, Region, design_quality
from solver.design.randomize import run_order
from solver.design.runsheet import runsheet_rows
from solver.rsm.terms import Term
from solver.study.schema import Study


@dataclass(frozen=True)
class Augmentation:
    kind: str  # ccd | foldover | d-optimal
    existing: NDArray[np.float64]  # (n0, k) coded
    existing_block: NDArray[np.int64]  # (n0,)
    added: NDArray[np.float64]  # (m, k) coded
    added_block: NDArray[np.int64]  # (m,)
    added_type: tuple[PointType, ...]
    model: str
    quality_before: DesignQuality | None
    quality_after: DesignQuality
    study: Study  # describes the combined design (the same study when no other is needed)
    notes: list[str] = field(default_factory=list)

    @property
    def combined(self) -> NDArray[np.float64]:
        return np.vstack([self.existing, self.added])

    def design(self, seed: int) -> DesignMatrix:
        """Existing runs first (as given), then the new ones randomised within their block."""
        n0, m = len(self.existing), len(self.added)
        coded = self.combined
        block = np.concatenate([self.existing_block, self.added_block]).astype(np.int64)
        new_order = run_order(self.added_block, seed=seed, randomize=True) + n0
        order = np.concatenate([np.arange(1, n0 + 1), new_order]).astype(np.int64)
        kinds = list(classify_by_geometry(self.existing)) + list(self.added_type)
        return DesignMatrix(
            factors=tuple(self.study.factors), coded=coded,
            actual=to_actual(coded, self.study.factors),
            std_order=np.arange(1, n0 + m + 1, dtype=np.int64), run_order=order, block=block,
            point_type=kinds, alpha=None, notes=list(self.notes),
        )

    def rows(self, table: ResultsTable, seed: int) -> list[dict[str, object]]:
        """The combined run sheet: runs made keep their results, new runs have empty cells."""
        rows = runsheet_rows(self.design(seed), self.study)
        n0 = len(self.existing)
        for row in rows:
            i = int(str(row["std"])) - 1
            if i < n0:
                for r in self.study.responses:
                    v = float(table.responses[r.name][i])
                    row[r.results_column] = "" if np.isnan(v) else v
        return rows

    def to_dict(self) -> dict[str, Any]:
        symbols = self.study.symbols()
        return {
            "kind": self.kind,
            "existing_runs": len(self.existing),
            "added_runs": [
                {"block": int(b), "point_type": t,
                 **{s: float(v) for s, v in zip(symbols, row, strict=True)}}
                for row, b, t in zip(self.added, self.added_block, self.added_type, strict=True)
            ],
            "added_actual": [
                {f.name: float(v) for f, v in zip(self.study.factors, row, strict=True)}
                for row in to_actual(self.added, self.study.factors)
            ],
            "model": self.model,
            "quality_before": None if self.quality_before is None
            else self.quality_before.to_dict(),
            "quality_after": self.quality_after.to_dict(),
            "notes": list(self.notes),
        }


def existing_blocks(table: ResultsTable) -> NDArray[np.int64]:
    n = len(table.run_ids)
    return (np.ones(n, dtype=np.int64) if table.blocks is None
            else np.asarray(table.blocks, dtype=np.int64))


def qualities(
    existing: NDArray[np.float64], added: NDArray[np.float64], terms: Sequence[Term],
    symbols: Sequence[str], region: Region,
) -> tuple[DesignQuality | None, DesignQuality]:
    """Design quality for ``terms`` before (None if too few runs to say) and after."""
    before = (design_quality(existing, terms, symbols=symbols, region=region)
              if len(existing) >= len(terms) else None)
    after = design_quality(np.vstack([existing, added]), terms, symbols=symbols, region=region)
    return before, after
