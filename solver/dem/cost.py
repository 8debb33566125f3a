"""What a run costs before it starts: wall time for a fidelity and a number of MPI ranks.

The model is the simplest one the measurements support (``python -m bench.scale`` fits it
and writes ``cost_model.json`` next to this module):

    wall(N) = overhead + W / (rate_f x S_f(N)),   S_f(N) = N / (1 + a_f (N - 1))

W is the run's particle-steps, known from its plan (``expected_particle_steps``); rate_f is
particle-steps per second on one rank, measured per fidelity f (a preset's straw density and
mesh work differ, so its rate does); a_f is the serial share that two ranks show at that
fidelity (Amdahl's law: S(2) = 2 / (1 + a)). It is per fidelity because it is not one
number: a small deck's ranks exchange about as much as a large one's while each has less to
compute (measured 2026-12-25: a = 1.67 at smoke, 2 ranks slower than one; 0.43 at bench,
twice as wide). a is not capped at 1, so the model predicts the slower run it measured
rather than an optimistic "no gain". Only 1 and 2 ranks are measured, so S(N) past 2 is the
law's extrapolation. A fidelity without a measured rate or share takes the one measured at
the nearest fidelity (sphere size, then chamber width), and the estimate says which.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from solver.dem.model.fidelity import fidelity
from solver.dem.model.plan import plan_run
from solver.dem.model.spec import RunSpec
from solver.dem.parallel import decompose, requested_ranks
from solver.dem.simulate import expected_particle_steps
from solver.errors import InputError

MODEL_FILE = Path(__file__).resolve().parent / "cost_model.json"
SCHEMA = "demdoe.cost-model/2"
UNMEASURED_SERIAL_FRACTION = 1.0  # no 2-rank run at all: assume a second rank gains nothing


def nearest_fidelity(name: str, measured: list[str]) -> str:
    """``name`` if it was measured, else the measured fidelity nearest in sphere size, then in
    chamber width (the two that set a deck's work per sphere and its share of messages)."""
    if name in measured:
        return name
    want = fidelity(name)

    def distance(k: str) -> tuple[float, float, str]:
        have = fidelity(k)
        return (abs(have.sphere_radius_mm - want.sphere_radius_mm),
                abs(math.log(have.width_m / want.width_m)), k)

    return min(measured, key=distance)


@dataclass(frozen=True)
class CostModel:
    rates: dict[str, float]  # fidelity -> particle-steps/s on one rank
    serial_fractions: dict[str, float]  # fidelity -> a, where 1 and 2 ranks were both run
    overhead_s: float
    source: str

    def rate_for(self, name: str) -> tuple[float, str]:
        """(rate, the fidelity it was measured at) for fidelity ``name``."""
        at = nearest_fidelity(name, sorted(self.rates))
        return self.rates[at], at

    def serial_fraction_for(self, name: str) -> tuple[float, str | None]:
        """(a, the fidelity it was measured at; None: never measured) for ``name``."""
        if not self.serial_fractions:
            return UNMEASURED_SERIAL_FRACTION, None
        at = nearest_fidelity(name, sorted(self.serial_fractions))
        return self.serial_fractions[at], at

    def speedup(self, ranks: int, name: str) -> float:
        a = self.serial_fraction_for(name)[0]
        return ranks / (1.0 + a * (ranks - 1))

    def as_dict(self) -> dict[str, Any]:
        return {"schema": SCHEMA, "rates": self.rates, "serial_fractions": self.serial_fractions,
                "overhead_s": self.overhead_s, "source": self.source}


@dataclass(frozen=True)
class Estimate:
    """The predicted wall time of one run."""

    wall_s: float
    ranks: int
    particle_steps: float
    rate_fidelity: str  # where the rate was measured (differs: extrapolated)
    scaling_fidelity: str | None  # where the serial share was measured (None: never)

    @property
    def core_hours(self) -> float:
        return self.wall_s * self.ranks / 3600.0


def load_model(path: Path | None = None) -> CostModel:
    """The fitted model (``bench.scale`` writes it); InputError if it is missing or bad."""
    path = path or MODEL_FILE
    try:
        data = json.loads(path.read_text())
        if data.get("schema") != SCHEMA:
            raise ValueError(f"schema {data.get('schema')!r}, not {SCHEMA!r}")
        rates = {str(k): float(v) for k, v in data["rates"].items()}
        if not rates or min(rates.values()) <= 0:
            raise ValueError("no positive rates")
        fractions = {str(k): float(v) for k, v in data["serial_fractions"].items()}
        if any(not math.isfinite(v) or v < 0 for v in fractions.values()):
            raise ValueError("a serial fraction is negative or not finite")
        for name in [*rates, *fractions]:
            fidelity(name)  # an unknown fidelity name: InputError naming it
        return CostModel(rates=rates, serial_fractions=fractions,
                         overhead_s=float(data["overhead_s"]), source=str(data["source"]))
    except (OSError, ValueError, KeyError, TypeError, AttributeError, InputError) as err:
        raise InputError(f"no usable cost model at {path}: {err}", field="cost_model",
                         hint="python -m bench.scale --write-model fits one") from None


def fit(runs: list[dict[str, Any]], source: str) -> CostModel:
    """Fit each fidelity's rate (its one-rank runs) and serial fraction (from its mean 1- and
    2-rank times per particle-step; never below 0, above 1 when two ranks are slower) and the
    overhead (the smallest non-LIGGGHTS time seen). ``runs``: dicts with fidelity, ranks,
    particle_steps, wall_s, liggghts_s."""
    rates: dict[str, float] = {}
    fractions: dict[str, float] = {}
    for name in sorted({r["fidelity"] for r in runs}):
        one = [r for r in runs if r["fidelity"] == name and r["ranks"] == 1]
        two = [r for r in runs if r["fidelity"] == name and r["ranks"] == 2]
        if not one:
            continue
        rates[name] = sum(r["particle_steps"] for r in one) / sum(r["liggghts_s"] for r in one)
        if two:
            t1 = sum(r["liggghts_s"] / r["particle_steps"] for r in one) / len(one)
            t2 = sum(r["liggghts_s"] / r["particle_steps"] for r in two) / len(two)
            fractions[name] = max(0.0, 2.0 * t2 / t1 - 1.0)
    if not rates:
        raise InputError("no one-rank runs to fit a rate from", field="runs")
    overhead = min(max(0.0, r["wall_s"] - r["liggghts_s"]) for r in runs)
    return CostModel(rates=rates, serial_fractions=fractions, overhead_s=overhead,
                     source=source)


def estimate(spec: RunSpec, model: CostModel, ranks: int | None = None) -> Estimate:
    """The run's predicted wall time on ``ranks`` (default: its own cores, as a cluster job
    asks them, not capped at this machine). Raises InputError for a rank count its chamber
    cannot be split into."""
    plan = plan_run(spec)
    n = decompose(plan, ranks if ranks is not None else requested_ranks(spec, here=False)).ranks
    work = expected_particle_steps(plan)
    rate, measured_at = model.rate_for(spec.fidelity)
    wall = model.overhead_s + work / (rate * model.speedup(n, spec.fidelity))
    return Estimate(wall_s=wall, ranks=n, particle_steps=work, rate_fidelity=measured_at,
                    scaling_fidelity=model.serial_fraction_for(spec.fidelity)[1])


def study_run_estimates(study: Any, fidelity_name: str | None = None,
                        model: CostModel | None = None) -> list[Estimate]:
    """The estimate of every design point of a study with a LIGGGHTS simulation block."""
    from solver.dem.model.study_block import point_spec, simulation_block
    from solver.design import build_design

    model = model or load_model()
    block = simulation_block(study, fidelity_name)
    design = build_design(study)
    return [estimate(point_spec(study, block, {f.name: float(design.actual[i, j])
                                               for j, f in enumerate(study.factors)}), model)
            for i in range(design.n_runs)]
