"""Simulation against measurement: find where they disagree, name the missing effect, add
it, and show the gap shrink (docs/discrepancy.md).

Entry point: :func:`investigate` with a study, its measured data
(:func:`read_measured`) and an :class:`EffectSimulator` (the synthetic backend, or the DEM
model). The package imports nothing of the service.
"""

from solver.discrepancy.measured import Measured, measured_from_text, read_measured
from solver.discrepancy.simulator import Candidate, EffectSimulator
from solver.discrepancy.workflow import SCHEMA, Options, investigate

__all__ = ["SCHEMA", "Candidate", "EffectSimulator", "Measured", "Options", "investigate",
           "measured_from_text", "read_measured"]
