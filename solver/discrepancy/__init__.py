"""Simulation against measurement: find where they disagree, name the missing effect, add
it, and show the gap shrink (docs/discrepancy.md).

Entry point: :func:`investigate` with a study, its measured data
(:func:`read_measured`) and an :class:`EffectSimulator` (the synthetic backend, or the DEM
model). The package imports nothing of the service.

The names below are imported on first use (PEP 562), not with the package: the CLI reads
light definitions of its submodules (``calibrate.SEARCHES`` for ``--calibration``) when it
builds its parser, and ``demdoe --help`` must not wait for numpy and scipy.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from solver.discrepancy.measured import Measured, measured_from_text, read_measured
    from solver.discrepancy.simulator import Candidate, EffectSimulator
    from solver.discrepancy.workflow import SCHEMA, Options, investigate

_WHERE = {"Measured": "measured", "measured_from_text": "measured",
          "read_measured": "measured", "Candidate": "simulator",
          "EffectSimulator": "simulator", "SCHEMA": "workflow", "Options": "workflow",
          "investigate": "workflow"}

__all__ = ["SCHEMA", "Candidate", "EffectSimulator", "Measured", "Options", "investigate",
           "measured_from_text", "read_measured"]


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f"solver.discrepancy.{_WHERE[name]}"), name)
    globals()[name] = value
    return value
