"""The DEM backend: each design point is a real LIGGGHTS run of the chopper model.

The study's ``simulation`` block (validated by :mod:`solver.dem.model.study_block`) maps the
study's factors to the run specification and its responses to simulation outputs; this
backend only translates between those names and :func:`solver.dem.simulate.simulate`.
"""

from __future__ import annotations

import threading
from pathlib import Path

from solver.dem.model.plan import plan_run
from solver.dem.model.study_block import SimulationBlock, point_spec, simulation_block
from solver.dem.parallel import decompose, requested_ranks
from solver.dem.simulate import simulate, time_budget_s
from solver.errors import InputError, SimulationError
from solver.study.schema import Study


class LiggghtsBackend:
    """Runs the chopper model for each point; responses by the study's names."""

    def __init__(self, study: Study, block: SimulationBlock):
        self._study = study
        self._block = block
        specs = [point_spec(study, block, corner) for corner in _corners(study)]
        self._time_limit_s = max(time_budget_s(spec) for spec in specs)
        for spec in specs:  # a rank count the chamber cannot take: refused before queueing
            try:  # the most a run may ask (a cluster job's); a run made here takes fewer
                decompose(plan_run(spec), requested_ranks(spec, here=False))
            except InputError as err:
                err.field = f"simulation.run.{err.field}"
                raise

    @classmethod
    def from_study(cls, study: Study) -> LiggghtsBackend:
        """Validate the simulation block against the study before any run is queued."""
        return cls(study, simulation_block(study))

    @property
    def time_limit_s(self) -> float:
        """The largest run budget over the corners of the factor box: the most straw (fastest
        feed) and the longest run set it."""
        return self._time_limit_s

    def cores(self, point: dict[str, float]) -> int:
        """The MPI ranks of this point's run as a cluster job asks them (its spec's cores,
        else the fidelity's, whatever this machine has)."""
        return requested_ranks(point_spec(self._study, self._block, point), here=False)

    def run(
        self, point: dict[str, float], run_dir: Path, cancel: threading.Event | None = None
    ) -> dict[str, float]:
        spec = point_spec(self._study, self._block, point)
        result = simulate(spec, run_dir, cancel=cancel)
        out: dict[str, float] = {}
        for response, output in self._block.responses.items():
            value = result.responses.get(output)
            if not isinstance(value, int | float):
                raise SimulationError(
                    f"the run produced no number for {output}",
                    field=f"simulation.responses.{response}",
                    retryable=False,
                )
            out[response] = float(value)
        return out


def _corners(study: Study) -> list[dict[str, float]]:
    corners: list[dict[str, float]] = [{}]
    for f in study.factors:
        corners = [{**c, f.name: v} for c in corners for v in (f.low, f.high)]
    return corners
