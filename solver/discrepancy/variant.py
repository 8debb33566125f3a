"""One simulation of a discrepancy investigation as a backend run: a point with effects
set and a seed given, in the run directory the service hands it.

The service's workers run an investigation's simulations as ordinary runs of the study
(solver/discrepancy/replay.py); a run's ``variant`` says what it simulates besides its
factors. :func:`point_backend` is the study's backend for a run of its design and, for a
variant, the study's effect simulator (synthetic or the DEM model) behind the same
:class:`~solver.backends.base.SimulationBackend` protocol, so the worker, its process
group, time limit and retries treat both alike. Its values are those the workflow gets
from ``simulate`` in process, seed for seed.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from solver.backends.base import SimulationBackend
from solver.backends.select import get_backend
from solver.errors import InputError, SimulationError
from solver.study.schema import Study

if TYPE_CHECKING:
    from solver.discrepancy.dem import DemEffects


class _Variant:
    def __init__(self, study: Study, effects: Mapping[str, float], seed: int,
                 backend: SimulationBackend):
        self.study = study
        self.effects = {str(k): float(v) for k, v in effects.items()}
        self.seed = int(seed)
        self._backend = backend  # the study's own: its time limit and MPI ranks

    @property
    def time_limit_s(self) -> float:
        return self._backend.time_limit_s

    def cores(self, point: dict[str, float]) -> int:
        cores = getattr(self._backend, "cores", None)
        return int(cores(point)) if callable(cores) else 1

    def _row(self, point: Mapping[str, float]) -> dict[str, float]:
        missing = [f.name for f in self.study.factors if f.name not in point]
        if missing:
            raise SimulationError(f"the point has no value for {missing}", retryable=False)
        return {f.name: float(point[f.name]) for f in self.study.factors}


class SyntheticVariant(_Variant):
    def run(self, point: dict[str, float], run_dir: Path,
            cancel: threading.Event | None = None) -> dict[str, float]:
        from solver.backends.synthetic import SyntheticBackend

        run_dir.mkdir(parents=True, exist_ok=True)
        sim = SyntheticBackend.from_study(self.study)
        x = np.array([list(self._row(point).values())])
        out = {n: float(v[0, 0]) for n, v in sim.simulate(x, self.effects, [self.seed]).items()}
        (run_dir / "synthetic.log").write_text(
            f"synthetic run {run_dir.name}: {point} effects {self.effects} seed {self.seed}"
            f" -> {out}\n", encoding="utf-8")
        return out


class DemVariant(_Variant):
    def simulator(self, run_dir: Path) -> DemEffects:
        from solver.discrepancy.dem import DemEffects

        return DemEffects(self.study, run_dir)

    def run(self, point: dict[str, float], run_dir: Path,
            cancel: threading.Event | None = None) -> dict[str, float]:
        return self.simulator(run_dir).run_point(self._row(point), self.effects, self.seed,
                                                 run_dir, cancel)


def point_backend(study: Study, variant: Mapping[str, Any] | None) -> SimulationBackend:
    """The backend that runs one run of ``study``: its own for a design run, its effect
    simulator with the variant's effects and seed for an investigation's run."""
    backend = get_backend(study)
    if variant is None:
        return backend
    effects, seed = dict(variant.get("effects") or {}), int(variant.get("seed", 0))
    name = (study.simulation or {}).get("backend")
    if name == "synthetic":
        return SyntheticVariant(study, effects, seed, backend)
    if name in (None, "liggghts"):
        return DemVariant(study, effects, seed, backend)
    raise InputError(f"the {name} backend has no effects to switch on",
                     field="simulation.backend")
