"""What a run costs before it starts: wall time for a fidelity and a number of MPI ranks.

The model is the simplest one the measurements support (``python -m bench.scale`` fits it
and writes ``cost_model.json`` next to this module):

    wall(N) = overhead + W / (rate_fidelity x S(N)),   S(N) = N / (1 + a (N - 1))

W is the run's particle-steps, known from its plan (``expected_particle_steps``); rate is
particle-steps per second on one rank, measured per fidelity (a preset's straw density and
mesh work differ, so its rate does); ``a`` is the serial share that two ranks show
(Amdahl's law: S(2) = 2 / (1 + a)). A fidelity without a measured rate takes the rate of
the measured one nearest in sphere size, and the estimate says so.
"""

from __future__ import annotations

import json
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
SCHEMA = "demdoe.cost-model/1"


@dataclass(frozen=True)
class CostModel:
    rates: dict[str, float]  # fidelity -> particle-steps/s on one rank
    serial_fraction: float
    overhead_s: float
    source: str

    def speedup(self, ranks: int) -> float:
        return ranks / (1.0 + self.serial_fraction * (ranks - 1))

    def rate_for(self, name: str) -> tuple[float, str]:
        """(rate, the fidelity it was measured at) for fidelity ``name``."""
        if name in self.rates:
            return self.rates[name], name
        radius = fidelity(name).sphere_radius_mm
        nearest = min(self.rates, key=lambda k: (abs(fidelity(k).sphere_radius_mm - radius),
                                                 -self.rates[k]))
        return self.rates[nearest], nearest

    def as_dict(self) -> dict[str, Any]:
        return {"schema": SCHEMA, "rates": self.rates, "serial_fraction": self.serial_fraction,
                "overhead_s": self.overhead_s, "source": self.source}


@dataclass(frozen=True)
class Estimate:
    """The predicted wall time of one run."""

    wall_s: float
    ranks: int
    particle_steps: float
    rate_fidelity: str  # where the rate was measured (differs: extrapolated)

    @property
    def core_hours(self) -> float:
        return self.wall_s * self.ranks / 3600.0


def load_model(path: Path | None = None) -> CostModel:
    """The fitted model (``bench.scale`` writes it); InputError if it is missing or bad."""
    path = path or MODEL_FILE
    try:
        data = json.loads(path.read_text())
        if data.get("schema") != SCHEMA:
            raise ValueError(f"schema {data.get('schema')!r}")
        rates = {str(k): float(v) for k, v in data["rates"].items()}
        if not rates or min(rates.values()) <= 0:
            raise ValueError("no positive rates")
        return CostModel(rates=rates, serial_fraction=float(data["serial_fraction"]),
                         overhead_s=float(data["overhead_s"]), source=str(data["source"]))
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise InputError(f"no usable cost model at {path}: {err}", field="cost_model",
                         hint="python -m bench.scale --write-model fits one") from None


def fit(runs: list[dict[str, Any]], source: str) -> CostModel:
    """Fit rates (one-rank runs per fidelity), the serial fraction (the mean of what every
    pair of 1- and 2-rank runs of a fidelity gives) and the overhead (the smallest
    non-LIGGGHTS time seen). ``runs``: dicts with fidelity, ranks, particle_steps, wall_s,
    liggghts_s."""
    rates: dict[str, float] = {}
    fractions: list[float] = []
    for name in sorted({r["fidelity"] for r in runs}):
        one = [r for r in runs if r["fidelity"] == name and r["ranks"] == 1]
        two = [r for r in runs if r["fidelity"] == name and r["ranks"] == 2]
        if not one:
            continue
        rates[name] = sum(r["particle_steps"] for r in one) / sum(r["liggghts_s"] for r in one)
        if two:
            t1 = sum(r["liggghts_s"] / r["particle_steps"] for r in one) / len(one)
            t2 = sum(r["liggghts_s"] / r["particle_steps"] for r in two) / len(two)
            fractions.append(min(1.0, max(0.0, 2.0 * t2 / t1 - 1.0)))
    if not rates:
        raise InputError("no one-rank runs to fit a rate from", field="runs")
    overhead = min(max(0.0, r["wall_s"] - r["liggghts_s"]) for r in runs)
    fraction = sum(fractions) / len(fractions) if fractions else 1.0
    return CostModel(rates=rates, serial_fraction=fraction, overhead_s=overhead, source=source)


def estimate(spec: RunSpec, model: CostModel, ranks: int | None = None) -> Estimate:
    """The run's predicted wall time on ``ranks`` (default: its own cores, as a cluster job
    asks them, not capped at this machine). Raises InputError for a rank count its chamber
    cannot be split into."""
    plan = plan_run(spec)
    n = decompose(plan, ranks if ranks is not None else requested_ranks(spec, here=False)).ranks
    work = expected_particle_steps(plan)
    rate, measured_at = model.rate_for(spec.fidelity)
    wall = model.overhead_s + work / (rate * model.speedup(n))
    return Estimate(wall_s=wall, ranks=n, particle_steps=work, rate_fidelity=measured_at)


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
