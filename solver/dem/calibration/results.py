"""What a virtual test returns, and how it is written down (CSV, plot, JSON-ready dict)."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from solver.rsm.jsonable import json_safe


@dataclass(frozen=True)
class VirtualTestResult:
    """Figures of one virtual test (SI unless the key says mm), its curve and its files."""

    test: str  # bending | shear | repose
    fidelity: str
    figures: dict[str, Any]
    curve: list[list[float]]  # [displacement_mm, load_n] (repose: [radius_mm, height_mm])
    details: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    files: dict[str, str] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """The JSON document: figures at the top level, then curve, details, notes, files."""
        return {"test": self.test, "fidelity": self.fidelity, "status": "completed",
                **json_safe(self.figures), "curve": self.curve,
                "details": json_safe(self.details), "notes": list(self.notes),
                "files": dict(self.files)}


def write_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence[float]]) -> Path:
    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        writer.writerows([[f"{v:.9g}" for v in row] for row in rows])
    return path
