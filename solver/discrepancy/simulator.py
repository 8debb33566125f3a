"""What the workflow needs of a simulator: responses at settings, with effects set.

The same workflow code runs on the DEM model and on the synthetic backend, so it sees only
this protocol. An *effect* is a candidate explanation with one strength: a named physics
switch (strength 0 = off) or a mis-set existing parameter (strength = its relative change,
0 = as the model has it). ``simulate`` with no effects is the model as the study has it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
from numpy.typing import NDArray

from solver.errors import InputError

Kind = Literal["switch", "existing"]


@dataclass(frozen=True)
class Candidate:
    """One candidate effect: its strength's meaning, range and the strengths its signature
    is simulated at."""

    name: str
    kind: Kind
    parameter: str  # what the strength sets, e.g. "air_drag.rotor_inflow_ratio"
    low: float
    high: float
    trial_strengths: tuple[float, ...]
    description: str = ""

    def __post_init__(self) -> None:
        if not self.low <= 0.0 <= self.high or self.low == self.high:
            raise ValueError(f"{self.name}: the strength range must hold 0 (the model as is)")
        if not self.trial_strengths or any(s == 0 or not self.low <= s <= self.high
                                            for s in self.trial_strengths):
            raise ValueError(f"{self.name}: trial strengths must be non-zero, inside the range")


Runs = dict[str, NDArray[np.float64]]
"""Response name -> (settings, seeds) array of simulated values."""

Request = tuple[NDArray[np.float64], Mapping[str, float], Sequence[int]]
"""The arguments of one ``simulate`` call: settings, effects, seeds."""


class EffectSimulator(Protocol):
    """A simulator the discrepancy workflow can switch effects on in."""

    @property
    def responses(self) -> tuple[str, ...]:
        """The responses it simulates (the study's names)."""
        ...

    def candidates(self) -> list[Candidate]:
        """Every effect it can switch on."""
        ...

    def simulate(self, settings: NDArray[np.float64], effects: Mapping[str, float],
                 seeds: Sequence[int]) -> Runs:
        """Each response at each setting (rows, actual units, the study's factor order) and
        seed, with ``effects`` (candidate name -> strength) on and all others as the study
        has them. A seed is the same random stream whatever the effects (common random
        numbers), so differences between strengths are not swamped by seed scatter."""
        ...


def simulate_many(sim: EffectSimulator, requests: Sequence[Request]) -> list[Runs]:
    """Several ``simulate`` calls that do not depend on each other's values, so a simulator
    that can (the service's replay, :mod:`solver.discrepancy.replay`) takes them as one
    batch; any other answers them one by one."""
    many = getattr(sim, "simulate_many", None)
    if many is not None:
        return list(many(requests))
    return [sim.simulate(*req) for req in requests]


def choose_candidates(all_candidates: Sequence[Candidate], names: Sequence[str] | None
                      ) -> list[Candidate]:
    """The candidates the user asked for (all when ``names`` is None), by name."""
    if names is None:
        return list(all_candidates)
    by_name = {c.name: c for c in all_candidates}
    unknown = [n for n in names if n not in by_name]
    if unknown:
        raise InputError(f"no effect named {unknown[0]!r}", field="effects",
                         hint=f"one of {', '.join(by_name)}")
    if not names:
        raise InputError("name at least one effect", field="effects")
    return [by_name[n] for n in dict.fromkeys(names)]
