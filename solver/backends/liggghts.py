"""The DEM backend: each design point is a real LIGGGHTS run of the chopper model.

The study's ``simulation`` block (validated by :mod:`solver.dem.model.study_block`) maps the
study's factors to the run specification and its responses to simulation outputs; this
backend only translates between those names and :func:`solver.dem.simulate.simulate`.

Each run gets a seed of its own (:func:`run_seed`), drawn from the study's seed (the
block's ``run.seed``, else the run specification's default) and the run's name. A DEM run
is deterministic per seed, so with one seed for every run the replicated centre points of a
design were the same run repeated: identical responses, no pure error, a lack-of-fit test
with nothing to test against, and the same run paid for five times. Seeded by the run's
name, replicates scatter as real trials do, a retried run (a new attempt directory of the
same run) keeps its seed, and the CLI and the service (both name runs ``run-NNNN`` by run
number) give a study's run the same seed.
"""

from __future__ import annotations

import threading
import zlib
from pathlib import Path

import numpy as np

from solver.backends.base import run_identity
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
        spec = spec.model_copy(update={"seed": run_seed(spec.seed, run_identity(run_dir)[0])})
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


def run_seed(study_seed: int, run_name: str) -> int:
    """The seed of the run called ``run_name`` (:func:`solver.backends.base.run_name`): a
    function of the study's seed and the run's name only, in the run specification's range
    [0, 2**31 - 1]."""
    rng = np.random.default_rng([study_seed, zlib.crc32(run_name.encode())])
    return int(rng.integers(0, 2**31 - 1, endpoint=True))


def _corners(study: Study) -> list[dict[str, float]]:
    corners: list[dict[str, float]] = [{}]
    for f in study.factors:
        corners = [{**c, f.name: v} for c in corners for v in (f.low, f.high)]
    return corners
