"""How step 3 searches the named effect's strength: one definition for the workflow's
options, the REST body and the CLI's ``--calibration`` choices. A module of its own, free of
numpy and scipy, because the CLI reads it when it builds its parser."""

from __future__ import annotations

from typing import Literal, get_args

Search = Literal["batched", "brent"]
""""batched": a grid of strengths then its parabola's vertex, two rounds of simulations
(the default; solver/discrepancy/calibrate.py); "brent": a bounded Brent search, one
simulation a step."""
SEARCHES: tuple[Search, ...] = get_args(Search)
DEFAULT_SEARCH: Search = "batched"
