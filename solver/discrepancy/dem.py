"""The DEM model as an effect simulator: the device model's physics switches, and two of
its existing parameters, with one strength each.

A strength of 0 is the study's model as its ``simulation`` block has it. A switch's strength
is the value of its main parameter with the switch on (air drag: the rotor's inflow ratio;
blade wear: the worn length; ...); an existing parameter's strength is its relative change
from the study's value. Every (setting, seed, effects) is one real LIGGGHTS run in its own
directory named by the run specification's key, so a repeated request (the baseline at the
held-out settings, a calibration step at a strength already simulated) reuses its result.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from solver.discrepancy.simulator import Candidate, Request, Runs
from solver.errors import DemdoeError, SimulationError
from solver.study.schema import Study

Override = Callable[[float, Mapping[str, float]], dict[str, Any]]
"""strength, the study's parameter values -> run-specification fields to merge."""


def _switch(name: str, field: str, offset: float = 0.0) -> Override:
    def override(s: float, _base: Mapping[str, float]) -> dict[str, Any]:
        return {"physics": {name: {"enabled": True, field: offset + s}}}
    return override


def _relative(param: str) -> Override:
    def override(s: float, base: Mapping[str, float]) -> dict[str, Any]:
        return {"params": {param: base[param] * (1.0 + s)}}
    return override


CANDIDATES: dict[str, tuple[Candidate, Override]] = {
    c.name: (c, o) for c, o in (
        (Candidate("air_drag", "switch", "air_drag.rotor_inflow_ratio", 0.0, 0.3, (0.15, 0.3),
                   "drag with the rotor's updraft"), _switch("air_drag", "rotor_inflow_ratio")),
        (Candidate("moisture_bonds", "switch", "moisture_bonds.moisture_pct - 62.45", -20.0,
                   20.0, (-10.0, 10.0), "bonds weaker and softer with moisture"),
         _switch("moisture_bonds", "moisture_pct", 62.45)),
        (Candidate("swinging_flails", "switch", "swinging_flails.tip_load_n", 0.0, 60.0,
                   (15.0, 30.0), "flails trailing under load"),
         _switch("swinging_flails", "tip_load_n")),
        (Candidate("straw_ground", "switch", "straw_ground.friction", 0.0, 1.2, (0.6,),
                   "soil friction on straw"), _switch("straw_ground", "friction")),
        (Candidate("non_steady_feed", "switch", "non_steady_feed.amplitude", 0.0, 1.0, (0.5,),
                   "fluctuating feed"), _switch("non_steady_feed", "amplitude")),
        (Candidate("blade_wear", "switch", "blade_wear.worn_length_mm", 0.0, 30.0, (15.0, 30.0),
                   "worn flail tips"), _switch("blade_wear", "worn_length_mm")),
        (Candidate("wet_adhesion", "existing", "jkr_surface_energy_straw_straw (relative)",
                   -0.9, 1.0, (-0.5, 0.5), "the wet straws' surface energy mis-set"),
         _relative("jkr_surface_energy_straw_straw")),
        # the bonds' break strength is their contact range's, not bond_normal_strength's
        # (solver/dem/straw.py study_target; docs/straw-model.md section 3)
        (Candidate("bond_strength", "existing", "bond_contact_range_factor (relative)", -0.5,
                   0.5, (-0.25, 0.25), "the bonds' break strength mis-set"),
         _relative("bond_contact_range_factor")),
    )}


def _merge(base: dict[str, Any], extra: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in extra.items():
        out[k] = _merge(dict(out.get(k) or {}), v) if isinstance(v, Mapping) else v
    return out


def _run_one(job: tuple[dict[str, Any], str]) -> dict[str, Any]:
    """One LIGGGHTS run in a worker process (or reuse of a finished one)."""
    from solver.dem.model.spec import parse_spec
    from solver.dem.simulate import load_result, simulate

    data, run_dir = job
    spec = parse_spec(data)
    done = load_result(Path(run_dir))
    if done and done.get("status") == "completed" and done.get("key") == spec.key():
        return {"status": "completed", "responses": done["responses"]}
    try:
        return {"status": "completed", "responses": simulate(spec, Path(run_dir)).responses}
    except DemdoeError as err:
        return {"status": "failed", "reason": err.one_line()}


class DemEffects:
    """The study's DEM model (its ``simulation`` block) with effects set per run."""

    def __init__(self, study: Study, work: Path, *, fidelity: str | None = None,
                 jobs: int = 1):
        from solver.dem.model.plan import _parameters
        from solver.dem.model.study_block import factor_map, point_spec, simulation_block

        self.study = study
        self.block = simulation_block(study, fidelity)
        self.work = Path(work)
        self.jobs = jobs
        self._factors = factor_map(study, self.block)
        centre = {f.name: f.center for f in study.factors}
        self._base_params = _parameters(point_spec(study, self.block, centre)).model_dump()

    @property
    def responses(self) -> tuple[str, ...]:
        return tuple(self.block.responses)

    def candidates(self) -> list[Candidate]:
        return [c for c, _ in CANDIDATES.values()]

    def spec_data(self, actual: Mapping[str, float], effects: Mapping[str, float],
                  seed: int) -> dict[str, Any]:
        """The run specification (as data) of one setting and seed with ``effects`` set."""
        data: dict[str, Any] = {**self.block.run, "fidelity": self.block.fidelity,
                                "seed": int(seed),
                                **{self._factors[n]: float(v) for n, v in actual.items()}}
        for name, s in effects.items():
            if name not in CANDIDATES:
                raise SimulationError(f"no DEM effect {name!r}", field="effects",
                                      retryable=False)
            if s != 0.0:
                data = _merge(data, CANDIDATES[name][1](float(s), self._base_params))
        return data

    def run_point(self, actual: Mapping[str, float], effects: Mapping[str, float], seed: int,
                  run_dir: Path, cancel: threading.Event | None = None) -> dict[str, float]:
        """One simulation in ``run_dir`` (a service run's directory): the responses by the
        study's names, as :meth:`simulate` would have them for this setting and seed."""
        from solver.dem.model.spec import parse_spec
        from solver.dem.simulate import simulate

        spec = parse_spec(self.spec_data(actual, effects, seed))
        result = simulate(spec, run_dir, cancel=cancel)
        out: dict[str, float] = {}
        for response, output in self.block.responses.items():
            value = result.responses.get(output)
            if not isinstance(value, int | float):
                raise SimulationError(f"the run produced no number for {output}",
                                      field=f"simulation.responses.{response}",
                                      retryable=False)
            out[response] = float(value)
        return out

    def simulate(self, settings: NDArray[np.float64], effects: Mapping[str, float],
                 seeds: Sequence[int]) -> Runs:
        return self.simulate_many([(settings, effects, seeds)])[0]

    def simulate_many(self, requests: Sequence[Request]) -> list[Runs]:
        """Several independent ``simulate`` calls (the signatures of every candidate, a
        calibration's grid) as one pool of runs: ``jobs`` LIGGGHTS runs stay busy across
        the requests instead of waiting for each request's slowest run."""
        from solver.dem.model.spec import parse_spec

        shapes: list[tuple[int, int]] = []
        jobs: list[tuple[dict[str, Any], str]] = []
        for settings, effects, seeds in requests:
            rows = np.atleast_2d(np.asarray(settings, dtype=float))
            shapes.append((rows.shape[0], len(seeds)))
            for row in rows:
                actual = {f.name: float(x)
                          for f, x in zip(self.study.factors, row, strict=True)}
                for seed in seeds:
                    data = json.loads(parse_spec(self.spec_data(actual, effects, seed))
                                      .model_dump_json())
                    jobs.append((data, str(self.work / parse_spec(data).key())))
        unique = list({d: (data, d) for data, d in jobs}.values())  # one run per directory
        if self.jobs > 1 and len(unique) > 1:
            with ProcessPoolExecutor(max_workers=min(self.jobs, len(unique))) as pool:
                done = dict(zip([d for _, d in unique], pool.map(_run_one, unique),
                                strict=True))
        else:
            done = {d: _run_one((data, d)) for data, d in unique}
        results = [done[d] for _, d in jobs]
        failed = [r["reason"] for r in results if r["status"] != "completed"]
        if failed:
            raise SimulationError(f"{len(failed)} of {len(jobs)} runs failed: {failed[0]}",
                                  field="simulation", retryable=False)
        out: list[Runs] = []
        start = 0
        for n_settings, n_seeds in shapes:
            part = results[start:start + n_settings * n_seeds]
            start += n_settings * n_seeds
            out.append({response: np.array([float(r["responses"][output]) for r in part])
                        .reshape(n_settings, n_seeds)
                        for response, output in self.block.responses.items()})
        return out
