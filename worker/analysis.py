"""The analysis of a study from its stored runs: the same pipeline as ``demdoe optimize``,
on the table :func:`store.results.results_table` makes of them."""

from __future__ import annotations

from solver.rsm.jsonable import json_safe
from store.results import results_table

__all__ = ["json_safe", "results_table"]
