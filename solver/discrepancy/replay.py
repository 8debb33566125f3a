"""The workflow replayed on stored simulations, so a service can run them as ordinary runs.

:class:`Replay` is an :class:`EffectSimulator` that answers from simulations already made
(one per setting, effects and seed: a :class:`Point`) and raises :class:`Pending` with the
points it lacks. The service runs the workflow with it; on :class:`Pending` it queues the
missing points as runs and stops; when they are in, it runs the workflow again from the
start. The workflow is a deterministic function of the simulated values (seeds are fixed
numbers, strengths come from the values), so each replay asks for the same points as the
one before and gets one batch further. Batches are as large as the workflow allows: the
calls it declares independent (:func:`simulate_many`) are checked together.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from solver.discrepancy.simulator import Candidate, EffectSimulator, Request, Runs
from solver.errors import SimulationError


@dataclass(frozen=True)
class Point:
    """One simulation: a setting (the study's factor order, actual units), the effects on
    (sorted by name) and the seed."""

    settings: tuple[float, ...]
    effects: tuple[tuple[str, float], ...]
    seed: int

    @classmethod
    def of(cls, settings: Sequence[float], effects: Mapping[str, float], seed: int) -> Point:
        return cls(tuple(float(x) for x in settings),
                   tuple(sorted((str(k), float(v)) for k, v in effects.items())), int(seed))

    def variant(self) -> dict[str, Any]:
        """What the run simulates besides its factors (stored with the run)."""
        return {"effects": dict(self.effects), "seed": self.seed}


def points(settings: NDArray[np.float64], effects: Mapping[str, float],
           seeds: Sequence[int]) -> list[Point]:
    """The simulations of one ``simulate`` call, settings by seeds (what is stored as runs;
    equal points are one run)."""
    rows = np.atleast_2d(np.asarray(settings, dtype=float))
    return [Point.of(row, effects, s) for row in rows for s in seeds]


class Pending(Exception):
    """The replay needs these simulations before it can go on (none of them stored)."""

    def __init__(self, points: Sequence[Point]):
        super().__init__(f"{len(points)} simulation(s) to run")
        self.points = list(dict.fromkeys(points))


class Replay:
    """The stored simulations as a simulator: ``done`` maps a point to its responses,
    ``failed`` to why it could not be simulated (the workflow cannot go on without it)."""

    def __init__(self, sim: EffectSimulator, done: Mapping[Point, Mapping[str, float]],
                 failed: Mapping[Point, str] | None = None):
        self._sim = sim
        self._done = done
        self._failed = failed or {}

    @property
    def responses(self) -> tuple[str, ...]:
        return self._sim.responses

    def candidates(self) -> list[Candidate]:
        return self._sim.candidates()

    def _check(self, points: Sequence[Point]) -> None:
        for p in points:
            if p in self._failed:
                raise SimulationError(
                    f"a simulation the investigation needs failed: {self._failed[p]}",
                    field="simulation", retryable=False)
        missing = [p for p in points if p not in self._done]
        if missing:
            raise Pending(missing)

    def _runs(self, points: Sequence[Point], n_rows: int, n_seeds: int) -> Runs:
        return {r: np.array([float(self._done[p][r]) for p in points]).reshape(n_rows, n_seeds)
                for r in self.responses}

    def simulate(self, settings: NDArray[np.float64], effects: Mapping[str, float],
                 seeds: Sequence[int]) -> Runs:
        pts = points(settings, effects, seeds)
        self._check(pts)
        return self._runs(pts, len(pts) // max(1, len(seeds)), len(seeds))

    def simulate_many(self, requests: Sequence[Request]) -> list[Runs]:
        """Every request's points checked at once: one batch for all that are missing."""
        per = [points(*req) for req in requests]
        self._check([p for pts in per for p in pts])
        return [self._runs(pts, len(pts) // max(1, len(req[2])), len(req[2]))
                for pts, req in zip(per, requests, strict=True)]


__all__ = ["Pending", "Point", "Replay", "points"]
