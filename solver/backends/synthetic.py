"""The synthetic backend: a fast simulator whose physical effects are known functions.

It exists so that the discrepancy workflow's statistics can be measured over hundreds of
trials (bench/discrepancy.py) and tested with an effect hidden in the data: the truth is
known exactly, which a DEM run never offers. The study's ``simulation`` block declares
everything (examples/synthetic_chopper_study.yaml):

    simulation:
      backend: synthetic
      seed: 0
      seed_sd: {chopping_rate: 0.3}          # the simulation's own scatter over seeds
      responses: {chopping_rate: {Intercept: 95, A: 1.5, A^2: -1.2}}   # coded terms
      effects:                               # what can be switched on, and what it does
        air_drag: {kind: switch, parameter: rotor_inflow_ratio, low: 0, high: 0.2,
                   trial: [0.1, 0.2], exponent: 1,
                   signature: {chopping_rate: {B: 10.0, Intercept: 5.0}}}
      on: {air_drag: 0.1}                    # effects on in the study's own runs

An effect at strength s adds ``sign(s) |s|^exponent * signature`` to each response. It is a
backend like the others (``run`` for the service's workers) and an
:class:`~solver.discrepancy.simulator.EffectSimulator` for the workflow.
"""

from __future__ import annotations

import threading
import zlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Literal, Self

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from solver.backends.base import run_identity
from solver.design.coding import to_coded
from solver.discrepancy.simulator import Candidate, Runs
from solver.errors import InputError, SimulationError
from solver.rsm.terms import Term, model_matrix, parse_term
from solver.study.load import validation_error_to_input_error
from solver.study.schema import Study

Polynomial = dict[str, float]
"""Coded term label (``Intercept``, ``A``, ``AB``, ``A^2``, ``A^3``) -> coefficient."""


class SyntheticEffect(BaseModel):
    """One effect the synthetic model can switch on."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: Literal["switch", "existing"] = "switch"
    parameter: str = "strength"
    description: str = ""
    low: float = 0.0
    high: float = 1.0
    trial: tuple[float, ...] = Field(default=(0.5, 1.0), min_length=1)
    exponent: float = Field(default=1.0, gt=0.0, le=4.0)
    signature: dict[str, Polynomial] = Field(min_length=1)

    @model_validator(mode="after")
    def _range(self) -> Self:
        if not self.low <= 0.0 <= self.high or self.low == self.high:
            raise ValueError("low <= 0 <= high, with low < high (0 is the model as is)")
        if any(s == 0 or not self.low <= s <= self.high for s in self.trial):
            raise ValueError("trial strengths must be non-zero and inside low..high")
        return self


class SyntheticSpec(BaseModel):
    """The ``simulation`` block of a study on the synthetic backend."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    backend: Literal["synthetic"]
    seed: int = Field(default=0, ge=0)
    seed_sd: float | dict[str, float] = 0.0
    responses: dict[str, Polynomial] = Field(min_length=1)
    effects: dict[str, SyntheticEffect] = Field(default_factory=dict)
    on: dict[str, float] = Field(default_factory=dict)
    time_limit_s: float = Field(default=60.0, gt=0)

    @model_validator(mode="after")
    def _names(self) -> Self:
        unknown = sorted(set(self.on) - set(self.effects))
        if unknown:
            raise ValueError(f"on names undeclared effects {unknown}")
        return self


def _poly(label_map: Polynomial, symbols: Sequence[str], field: str
          ) -> tuple[list[Term], NDArray[np.float64]]:
    terms: list[Term] = []
    for label in label_map:
        try:
            terms.append(parse_term(label, symbols))
        except ValueError as err:
            raise InputError(str(err), field=f"{field}.{label}",
                             hint=f"terms over the factor symbols {list(symbols)}") from None
    return terms, np.array(list(label_map.values()), dtype=float)


class SyntheticBackend:
    """Baseline polynomials plus declared effects plus seeded scatter."""

    def __init__(self, study: Study, spec: SyntheticSpec):
        self.study = study
        self.spec = spec
        sym = study.symbols()
        names = [r.name for r in study.responses]
        missing = sorted(set(names) - set(spec.responses))
        unknown = sorted(set(spec.responses) - set(names))
        if missing or unknown:
            raise InputError(f"responses must give every study response: missing {missing}, "
                             f"unknown {unknown}", field="simulation.responses")
        self._base = {n: _poly(spec.responses[n], sym, f"simulation.responses.{n}")
                      for n in names}
        self._effects: dict[str, dict[str, tuple[list[Term], NDArray[np.float64]]]] = {}
        for ename, eff in spec.effects.items():
            bad = sorted(set(eff.signature) - set(names))
            if bad:
                raise InputError(f"signature names unknown responses {bad}",
                                 field=f"simulation.effects.{ename}.signature")
            self._effects[ename] = {
                n: _poly(p, sym, f"simulation.effects.{ename}.signature.{n}")
                for n, p in eff.signature.items()}
        sd = spec.seed_sd
        self._seed_sd = {n: float(sd.get(n, 0.0)) if isinstance(sd, dict) else float(sd)
                         for n in names}

    @classmethod
    def from_study(cls, study: Study) -> SyntheticBackend:
        try:
            spec = SyntheticSpec.model_validate(study.simulation or {})
        except ValidationError as err:
            e = validation_error_to_input_error(err)
            field = "simulation" if e.field in (None, "study") else f"simulation.{e.field}"
            raise InputError(e.message, field=field, hint=e.hint) from None
        return cls(study, spec)

    # --- EffectSimulator ------------------------------------------------------------------
    @property
    def responses(self) -> tuple[str, ...]:
        return tuple(self._base)

    def candidates(self) -> list[Candidate]:
        return [Candidate(name, e.kind, f"{name}.{e.parameter}", e.low, e.high, e.trial,
                          e.description) for name, e in self.spec.effects.items()]

    def mean(self, settings: NDArray[np.float64], effects: Mapping[str, float]
             ) -> dict[str, NDArray[np.float64]]:
        """The noiseless responses with ``effects`` on top of the study's own ``on``."""
        unknown = sorted(set(effects) - set(self._effects))
        if unknown:
            raise InputError(f"no effect named {unknown[0]!r}", field="effects",
                             hint=f"one of {', '.join(self._effects)}")
        coded = to_coded(np.atleast_2d(settings), self.study.factors)
        out = {n: model_matrix(coded, t) @ b for n, (t, b) in self._base.items()}
        for ename, s in {**self.spec.on, **effects}.items():
            gain = float(np.sign(s) * abs(s) ** self.spec.effects[ename].exponent)
            for n, (t, b) in self._effects[ename].items():
                out[n] = out[n] + gain * (model_matrix(coded, t) @ b)
        return out

    def simulate(self, settings: NDArray[np.float64], effects: Mapping[str, float],
                 seeds: Sequence[int]) -> Runs:
        settings = np.atleast_2d(np.asarray(settings, dtype=float))
        mean = self.mean(settings, effects)
        out: Runs = {}
        for ri, (name, mu) in enumerate(mean.items()):
            noise = np.empty((settings.shape[0], len(seeds)))
            for i, row in enumerate(settings):
                key = zlib.crc32(np.ascontiguousarray(row).tobytes())
                for j, seed in enumerate(seeds):
                    rng = np.random.default_rng([self.spec.seed, int(seed), key, ri])
                    noise[i, j] = rng.standard_normal()
            out[name] = mu[:, None] + self._seed_sd[name] * noise
        return out

    # --- SimulationBackend ----------------------------------------------------------------
    @property
    def time_limit_s(self) -> float:
        return self.spec.time_limit_s

    def run(self, point: dict[str, float], run_dir: Path,
            cancel: threading.Event | None = None) -> dict[str, float]:
        """One run: its seed is drawn from the run directory's name, like the surrogate's."""
        run_dir.mkdir(parents=True, exist_ok=True)
        missing = [f.name for f in self.study.factors if f.name not in point]
        if missing:
            raise SimulationError(f"the point has no value for {missing}", retryable=False)
        x = np.array([[float(point[f.name]) for f in self.study.factors]])
        name, _ = run_identity(run_dir)
        seed = zlib.crc32(name.encode())
        out = {n: float(v[0, 0]) for n, v in self.simulate(x, {}, [seed]).items()}
        (run_dir / "synthetic.log").write_text(
            f"synthetic run {name}: {point} -> {out}\n", encoding="utf-8")
        return out
