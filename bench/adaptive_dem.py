"""Benchmark: one smoke-fidelity DEM study run both ways, side by side.

The same study (the reference factors and ranges: rotor speed 1800-2200 rpm, forward speed
0.8-1.2 m/s, clearance 8-12 cm; chopping rate maximised, mean power minimised) is run

- **way 1**, as a response-surface practitioner would: the 17-run Box-Behnken (5 centre
  points), analysed by the project pipeline (``pipeline.analyze`` + ``pipeline.optimize``,
  quadratic, no reduction), its desirability optimum;
- **way 2**, as an adaptive study: ``design: {type: adaptive, budget: 17}`` with the
  defaults (an 8-run Latin hypercube, then the loop), driven by the pure loop
  :func:`solver.adaptive.decide` as ``worker/adaptive.py`` drives it in the service; the
  recommendation (the loop's optimum) is recorded after every batch.

Every run is simulated by the study's own backend (:func:`solver.backends.get_backend`:
LIGGGHTS at ``smoke`` for the real thing; ``--backend surrogate`` swaps in fitted-looking
quadratics with noise, to test this bench's logic in seconds). Each run has a seed of its
own, the run's number in its arm (1..17), so replicated settings differ as real
replicates do; the two arms share those seeds (common random numbers: the n-th run of each
arm sees the same straw feed).

There is no known truth, so both recommendations are judged by simulation: confirmation
runs at each way's optimum with the same seeds (101, 102, ...) at both points, the measured
overall desirability D of each run by the study's own desirability functions (the limits
are fixed numbers, so D is on one scale for both arms), its mean and standard error, and
the paired difference per seed.

The desirability limits are chosen from the Box-Behnken's own runs: the observed minimum
and maximum of each response over its 17 runs (Design-Expert's default, so way 1's
analysis is what it would be without limits), fixed before either arm's optimum is
computed and then given to both. ``--limits`` overrides them.

Runs are cached by settings and seed in ``--work`` (``runs/<key>/bench-run.json``): a
crashed or capped bench resumes from the runs that finished. ``--runs-cap`` stops the bench
after that many simulations (cached ones count) and writes what it has, marked partial.

    python -m bench.adaptive_dem [--work DIR] [--seeds 3] [--runs-cap N] [--budget 17]
                                 [--jobs 2] [--batch 1] [--backend liggghts|surrogate]
                                 [--limits chopping_rate=LO:HI,power_mean=LO:HI]
                                 [--out bench/results/adaptive_dem.json]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import statistics
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from solver import pipeline
from solver.adaptive import Decision, Observation, decide
from solver.adaptive.loop import Cache, actual_points
from solver.adaptive.report import analysis_study
from solver.backends.base import SimulationBackend
from solver.backends.select import get_backend
from solver.data.results import ResultsTable
from solver.design import build_design
from solver.design.coding import to_coded
from solver.errors import DemdoeError, SimulationError
from solver.optimize.desirability import individual, overall, specs_from_study
from solver.study import load_study, study_from_mapping
from solver.study.schema import Study

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "bench" / "results"
BUDGET = 17
CONFIRM_SEED0 = 101  # confirmation seeds 101, 102, ...: never a design run's seed (1..17)
RUN_FILE = "bench-run.json"
RESPONSES = {"chopping_rate": "chopping_rate_pct", "power_mean": "power_mean_w"}
GOALS = {"chopping_rate": ("maximize", "%"), "power_mean": ("minimize", "W")}

# ``--backend surrogate``: a stand-in with the smoke responses' rough shape and scatter (a
# chopping-rate bowl inside the box, power rising with rotor and forward speed), only to
# test the bench's logic quickly; it is not a DEM result.
SURROGATE_MODELS = {
    "chopping_rate": {"Intercept": 50.0, "A": 5.0, "B": 2.0, "C": -3.0, "A^2": -4.0,
                      "C^2": -3.0, "AC": 1.0},
    "power_mean": {"Intercept": 30.0, "A": 6.0, "B": 8.0, "C": 1.0, "A^2": 1.0},
}
SURROGATE_NOISE = {"chopping_rate": 2.0, "power_mean": 1.0}


class RunsCapReached(RuntimeError):
    """The bench was asked for more simulations than ``--runs-cap`` allows."""


def base_document(backend: str = "liggghts") -> dict[str, Any]:
    """The study both arms share, without a design and without desirability limits (the
    limits come from the Box-Behnken's runs, :func:`limits_from`): the reference study's
    factors and ranges, the smoke example's two responses, the smoke simulation block."""
    ref = load_study(ROOT / "examples" / "reference_study.yaml")
    factors = [{"name": f.name, "symbol": f.symbol, "low": f.low, "high": f.high,
                "unit": f.unit} for f in ref.factors]
    responses = [{"name": n, "unit": unit, "goal": goal}
                 for n, (goal, unit) in GOALS.items()]
    simulation: dict[str, Any]
    if backend == "liggghts":
        # dumps none: the responses are read before the dumps go; a smoke run's frames are
        # ~100 MB that nothing here reads
        simulation = {"fidelity": "smoke", "responses": dict(RESPONSES),
                      "run": {"dumps": "none"}}
    elif backend == "surrogate":
        simulation = {"backend": "surrogate", "models": SURROGATE_MODELS,
                      "noise_sd": SURROGATE_NOISE}
    else:
        raise ValueError(f"unknown backend {backend!r}")
    return {"name": f"chopper-smoke-both-ways-{backend}",
            "factors": factors, "responses": responses,
            "model": {"order": "quadratic", "reduction": "none"},
            "optimizer": {"method": "desirability", "starts": 20, "seed": 1},
            "simulation": simulation}


def with_design(doc: Mapping[str, Any], design: Mapping[str, Any],
                limits: Mapping[str, tuple[float, float]] | None = None) -> Study:
    """The shared study with one arm's design and (once known) the fixed limits."""
    out = json.loads(json.dumps(doc))
    out["design"] = dict(design)
    for r in out["responses"]:
        if limits is not None:
            r["lower"], r["upper"] = limits[r["name"]]
    return study_from_mapping(out)


def bbd_design() -> dict[str, Any]:
    return {"type": "box_behnken", "center_points": 5, "seed": 1}


def adaptive_design(budget: int = BUDGET, batch: int = 1) -> dict[str, Any]:
    """The defaults (initial 8-run Latin hypercube, tolerances, acquisition), budget 17;
    ``max_batch`` is the slots the bench gives the loop."""
    return {"type": "adaptive", "budget": budget, "max_batch": batch, "seed": 1}


def seeded(study: Study, seed: int) -> Study:
    """The study whose backend runs at ``seed``: the DEM run's seed (``simulation.run``),
    or the surrogate backend's noise seed."""
    doc = study.model_dump(mode="json", exclude_unset=True)
    sim = dict(doc["simulation"])
    if sim.get("backend") == "surrogate":
        sim["seed"] = seed
    else:
        sim["run"] = {**sim.get("run", {}), "seed": seed}
    doc["simulation"] = sim
    return study_from_mapping(doc)


@dataclass
class RunRecord:
    """One simulation the bench asked for."""

    arm: str  # bbd | adaptive | confirm
    settings: dict[str, float]  # actual units
    seed: int
    responses: dict[str, float] | None  # None when the run failed
    status: str  # completed | failed
    wall_s: float  # of the simulation itself (the DEM runs on one core: its core-seconds)
    cached: bool
    key: str
    reason: str = ""


def run_key(settings: Mapping[str, float], seed: int, simulation: Mapping[str, Any]) -> str:
    """Settings (to 1e-9), seed and the simulation block: equal keys are the same run."""
    data = {"settings": {k: round(float(v), 9) for k, v in sorted(settings.items())},
            "seed": seed, "simulation": simulation}
    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class Runs:
    """Every simulation of the bench: at most ``jobs`` at once (threads; the DEM solver is
    a child process of each), cached in ``work/runs/<key>/``, counted against ``cap``."""

    def __init__(self, study: Study, work: Path, jobs: int = 2, cap: int | None = None,
                 log: Callable[[str], None] = print):
        self._study = study
        self._work = work
        self._cap = cap
        self._pool = ThreadPoolExecutor(max_workers=max(1, jobs))
        self._lock = threading.Lock()
        self._backends: dict[int, SimulationBackend] = {}
        self._log = log
        self.asked = 0
        self.simulated = 0  # not found in the cache
        self.records: list[RunRecord] = []
        self._asked: dict[str, Future[RunRecord]] = {}  # the same run asked twice: once

    def close(self, cancel: bool = False) -> None:
        """Wait for the runs asked for (they are cached for a resume), or drop the ones
        not yet started (``cancel``)."""
        self._pool.shutdown(wait=True, cancel_futures=cancel)

    def _backend(self, seed: int) -> SimulationBackend:
        with self._lock:
            if seed not in self._backends:
                self._backends[seed] = get_backend(seeded(self._study, seed))
            return self._backends[seed]

    def submit(self, arm: str, settings: Mapping[str, float], seed: int) -> Future[RunRecord]:
        """The run of ``settings`` at ``seed``; a run asked for before (both ways' optima
        at one setting) is not simulated twice."""
        key = run_key(settings, seed, self._study.simulation or {})
        with self._lock:
            if key in self._asked:
                return self._asked[key]
            if self._cap is not None and self.asked >= self._cap:
                raise RunsCapReached(f"--runs-cap {self._cap} reached")
            self.asked += 1
            fut = self._pool.submit(self._run, arm, dict(settings), seed)
            self._asked[key] = fut
            return fut

    def run(self, arm: str, settings: Mapping[str, float], seed: int) -> RunRecord:
        return self.submit(arm, settings, seed).result()

    def _run(self, arm: str, settings: dict[str, float], seed: int) -> RunRecord:
        sim = dict(self._study.simulation or {})
        key = run_key(settings, seed, sim)
        run_dir = self._work / "runs" / f"s{seed}-{key}"
        done = _load(run_dir / RUN_FILE)
        if done is not None and done.get("key") == key:
            rec = RunRecord(arm, settings, seed, done["responses"], "completed",
                            float(done["wall_s"]), True, key)
        else:
            t0 = time.monotonic()
            try:
                out = self._backend(seed).run(settings, run_dir)
            except SimulationError as err:
                rec = RunRecord(arm, settings, seed, None, "failed", time.monotonic() - t0,
                                False, key, err.message)
            else:
                rec = RunRecord(arm, settings, seed, {k: float(v) for k, v in out.items()},
                                "completed", time.monotonic() - t0, False, key)
                (run_dir / RUN_FILE).write_text(json.dumps(
                    {"key": key, "settings": settings, "seed": seed,
                     "responses": rec.responses, "wall_s": rec.wall_s}, indent=1) + "\n")
        with self._lock:
            self.records.append(rec)
            self.simulated += not rec.cached
        what = ("cached" if rec.cached else f"{rec.wall_s:.0f} s") if rec.responses else \
            f"FAILED {rec.reason}"
        vals = ", ".join(f"{k}={v:.4g}" for k, v in (rec.responses or {}).items())
        self._log(f"  [{arm} seed {seed}] {_fmt_settings(settings)}: {vals} ({what})")
        return rec


def _load(path: Path) -> dict[str, Any] | None:
    try:
        data = json.loads(path.read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None
    return data if isinstance(data, dict) else None


def _fmt_settings(settings: Mapping[str, float]) -> str:
    return " ".join(f"{k}={v:.4g}" for k, v in settings.items())


def _settings(study: Study, row: NDArray[np.float64]) -> dict[str, float]:
    return {f.name: float(v) for f, v in zip(study.factors, row, strict=True)}


def limits_from(records: Sequence[RunRecord], names: Sequence[str]
                ) -> dict[str, tuple[float, float]]:
    """Each response's observed (min, max) over the completed runs."""
    out = {}
    for n in names:
        vals = [r.responses[n] for r in records if r.responses is not None]
        out[n] = (min(vals), max(vals))
    return out


def measured_d(study: Study, values: Mapping[str, float]) -> float:
    """The overall desirability of one run's measured responses, by the study's own
    desirability functions and its fixed limits (no observed-range default)."""
    specs = specs_from_study(study, {})
    act = [s for s in specs if s.active]
    d = np.array([[float(individual(values[s.name], s)) for s in act]])
    return float(overall(d, [s.importance for s in act])[0])


def results_table(study: Study, records: Sequence[RunRecord]) -> ResultsTable:
    """The runs as the pipeline reads them (a failed run: NaN, as a missing result)."""
    names = [f.name for f in study.factors]
    actual = np.array([[r.settings[n] for n in names] for r in records], dtype=float)
    responses = {res.name: np.array([math.nan if r.responses is None
                                     else r.responses[res.name] for r in records])
                 for res in study.responses}
    return ResultsTable([str(i + 1) for i in range(len(records))], actual,
                        to_coded(actual, study.factors), responses)


def pipeline_optimum(study: Study, records: Sequence[RunRecord]) -> dict[str, Any]:
    """The project pipeline's analysis and desirability optimum of ``records``."""
    table = results_table(study, records)
    analysis = pipeline.analyze(study, table)
    opt = pipeline.optimize(study, table, analysis)["optimum"]
    fits = {}
    for name, resp in analysis.to_dict()["responses"].items():
        fits[name] = {"fit": resp.get("fit"), "lack_of_fit": resp.get("lack_of_fit")}
    return {"factors": opt["factors"], "factors_coded": opt["factors_coded"],
            "desirability": opt["desirability"],
            "predictions": {k: v["value"] for k, v in opt["predictions"].items()},
            "fit": fits}


def observations(study: Study, records: Sequence[RunRecord], batches: Sequence[int]
                 ) -> list[Observation]:
    """Completed runs as the loop sees them (``worker/adaptive.py``'s ``observations``)."""
    names = [f.name for f in study.factors]
    out = []
    for r, b in zip(records, batches, strict=True):
        if r.responses is None:
            continue
        coded = to_coded(np.array([r.settings[n] for n in names]), study.factors)
        out.append(Observation(tuple(float(v) for v in coded), dict(r.responses), b))
    return out


def run_adaptive(study: Study, runs: Runs, initial: Sequence[RunRecord],
                 log: Callable[[str], None] = print,
                 state: dict[str, Any] | None = None) -> dict[str, Any]:
    """The loop: ``decide`` on the completed runs, the batch it asks for run (seeds
    continue the run numbers), until it stops; each decision and its optimum recorded in
    ``state`` as it is made (so a capped bench keeps the trace so far)."""
    state = {} if state is None else state
    records: list[RunRecord] = state.setdefault("records", [])
    batches: list[int] = state.setdefault("batches", [])
    trace: list[dict[str, Any]] = state.setdefault("trace", [])
    records += initial
    batches += [0] * len(initial)
    state["decide_cpu_s"] = 0.0
    cache: Cache = {}
    batch = 0
    free = study.design.max_batch or 1
    while True:
        obs = observations(study, records, batches)
        c0 = time.thread_time()
        dec: Decision = decide(study, obs, spent=len(records), free=free, cache=cache)
        state["decide_cpu_s"] += time.thread_time() - c0
        assert dec.optimum is not None
        trace.append({"runs": len(records), "completed": len(obs), "action": dec.action,
                      "reason": dec.reason, "message": dec.message,
                      "optimum": dec.optimum.to_dict(),
                      "points_coded": dec.points.tolist()})
        opt = dec.optimum
        log(f"adaptive after {len(records)} runs: optimum {_fmt_settings(opt.actual)} "
            f"predicted D {opt.desirability:.3f} ({', '.join(opt.models.values())}); "
            f"{dec.action}: {dec.message}")
        if dec.action == "stop":
            break
        batch += 1
        settings = actual_points(study, dec.points)
        futs = [runs.submit("adaptive", s, len(records) + i + 1)
                for i, s in enumerate(settings)]
        new = [f.result() for f in futs]
        records += new
        batches += [batch] * len(new)
    state.update(stopped=trace[-1]["reason"], message=trace[-1]["message"],
                 optimum=trace[-1]["optimum"])
    return state


def _adaptive_section(state: Mapping[str, Any]) -> dict[str, Any]:
    """The loop's state as the JSON has it: its runs with their batches, the trace."""
    out = {k: v for k, v in state.items() if k not in ("records", "batches")}
    recs = state.get("records", [])
    out["runs"] = [{**asdict(r), "batch": b}
                   for r, b in zip(recs, state.get("batches", []), strict=True)]
    out.update(_arm_times(recs))
    return out


def confirmation(study: Study, points: Mapping[str, Mapping[str, float]],
                 records: Sequence[RunRecord]) -> dict[str, Any]:
    """Measured D (the study's desirability functions) at each way's point over the seeds,
    mean and standard error; per-response means; the paired differences by seed."""
    out: dict[str, Any] = {"points": {k: dict(v) for k, v in points.items()}, "at": {}}
    by: dict[str, dict[int, RunRecord]] = {}
    for way, settings in points.items():
        key = run_key(settings, 0, {})
        rows = {r.seed: r for r in records
                if r.responses is not None and run_key(r.settings, 0, {}) == key}
        by[way] = rows
        ds = [measured_d(study, r.responses) for r in rows.values() if r.responses]
        entry: dict[str, Any] = {"seeds": sorted(rows), "d": ds,
                                 "d_mean": statistics.mean(ds) if ds else math.nan,
                                 "d_se": _se(ds)}
        for res in study.responses:
            vals = [r.responses[res.name] for r in rows.values() if r.responses]
            entry[f"{res.name}_mean"] = statistics.mean(vals) if vals else math.nan
            entry[f"{res.name}_se"] = _se(vals)
        out["at"][way] = entry
    ways = list(points)
    if len(ways) == 2:
        a, b = ways
        common = sorted(set(by[a]) & set(by[b]))
        diff = [measured_d(study, by[a][s].responses or {})
                - measured_d(study, by[b][s].responses or {}) for s in common]
        out["paired"] = {"of": f"{a} - {b}", "seeds": common, "d_diff": diff,
                         "mean": statistics.mean(diff) if diff else math.nan,
                         "se": _se(diff)}
    return out


def _se(values: Sequence[float]) -> float:
    return statistics.stdev(values) / math.sqrt(len(values)) if len(values) > 1 else math.nan


def _arm_times(records: Sequence[RunRecord]) -> dict[str, float]:
    return {"n_runs": len(records), "failed": sum(r.responses is None for r in records),
            "run_wall_s_sum": sum(r.wall_s for r in records)}


def bench(work: Path, *, seeds: int = 3, budget: int = BUDGET, jobs: int = 2, batch: int = 1,
          backend: str = "liggghts", cap: int | None = None,
          limits: Mapping[str, tuple[float, float]] | None = None,
          log: Callable[[str], None] = print) -> dict[str, Any]:
    """Both ways, then the confirmation; a capped bench returns what it has (``partial``)."""
    doc = base_document(backend)
    plain = with_design(doc, bbd_design())
    names = [r.name for r in plain.responses]
    runs = Runs(plain, work, jobs, cap, log)
    out: dict[str, Any] = {"backend": backend, "budget": budget, "batch": batch,
                           "jobs": jobs, "confirm_seeds": seeds, "partial": True,
                           "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                           "load_at_start": list(os.getloadavg())}
    t0 = time.monotonic()
    failed = True
    state: dict[str, Any] = {}  # the adaptive loop's, as it goes
    try:
        # phase 1: the Box-Behnken and the adaptive initial design (neither needs limits)
        bbd_pts = build_design(plain)
        ad_plain = with_design(doc, adaptive_design(budget, batch))
        init_pts = build_design(ad_plain)
        log(f"phase 1: {bbd_pts.n_runs} Box-Behnken runs and the adaptive study's "
            f"{init_pts.n_runs} initial runs, {jobs} at a time")
        bbd_f = [runs.submit("bbd", _settings(plain, row), i + 1)
                 for i, row in enumerate(bbd_pts.actual)]
        init_f = [runs.submit("adaptive", _settings(plain, row), i + 1)
                  for i, row in enumerate(init_pts.actual)]
        bbd_runs = [f.result() for f in bbd_f]
        init_runs = [f.result() for f in init_f]
        out["phase1_wall_s"] = time.monotonic() - t0
        chosen = dict(limits) if limits else limits_from(bbd_runs, names)
        out["limits"] = {k: list(v) for k, v in chosen.items()}
        out["limits_from"] = "--limits" if limits else "the Box-Behnken's observed range"
        bbd = with_design(doc, bbd_design(), chosen)
        ad = with_design(doc, adaptive_design(budget, batch), chosen)
        out["study"] = ad.model_dump(mode="json", exclude_unset=True)

        c0 = time.thread_time()
        way1 = pipeline_optimum(bbd, bbd_runs)
        out["bbd"] = {"optimum": way1, "analysis_cpu_s": time.thread_time() - c0,
                      "runs": [asdict(r) for r in bbd_runs], **_arm_times(bbd_runs)}
        log(f"way 1 (Box-Behnken): optimum {_fmt_settings(way1['factors'])} predicted D "
            f"{way1['desirability']:.3f}")
        conf_seeds = [CONFIRM_SEED0 + i for i in range(seeds)]
        # the Box-Behnken's confirmation runs fill the slot the adaptive loop leaves free
        conf_f = [runs.submit("confirm", way1["factors"], s) for s in conf_seeds]

        t1 = time.monotonic()
        run_adaptive(ad, runs, init_runs, log, state)
        state["loop_wall_s"] = time.monotonic() - t1
        out["adaptive"] = _adaptive_section(state)
        ad_runs = state["records"]
        try:  # the final report's quadratic of the adaptive runs (no confirmation of it)
            out["adaptive"]["quadratic_of_runs"] = pipeline_optimum(analysis_study(ad),
                                                                    ad_runs)
        except DemdoeError as err:  # a report of what the fit said, not a crash
            out["adaptive"]["quadratic_of_runs"] = {"error": str(err)}
        rec = state["optimum"]["factors"]
        conf_f += [runs.submit("confirm", rec, s) for s in conf_seeds]
        conf_runs = [f.result() for f in conf_f]
        out["confirmation"] = confirmation(bbd, {"bbd": way1["factors"], "adaptive": rec},
                                           conf_runs)
        out["confirm_runs"] = [asdict(r) for r in conf_runs]
        out["partial"] = False
        failed = False
    except RunsCapReached as err:
        out["stopped_by"] = str(err)
        log(f"stopped: {err}; partial results")
        failed = False
        if state.get("trace"):
            out["adaptive"] = _adaptive_section(state)
    finally:
        runs.close(cancel=failed)
        out["wall_s"] = time.monotonic() - t0
        out["load_at_end"] = list(os.getloadavg())
        out["simulations_asked"] = runs.asked
        out["simulations_run"] = runs.simulated
        out["simulations_cached"] = runs.asked - runs.simulated
    return out


def _table(doc: dict[str, Any]) -> str:
    lines = []
    if "limits" in doc:
        lines.append("desirability limits (" + doc["limits_from"] + "): " + ", ".join(
            f"{k} {lo:.4g}..{hi:.4g}" for k, (lo, hi) in doc["limits"].items()))
    if "adaptive" in doc:
        lines += ["", "adaptive recommendation after each batch:",
                  f"{'runs':>4} {'rotor':>7} {'fwd':>6} {'clear':>6} {'pred D':>7} "
                  f"{'models':<20} action"]
        for t in doc["adaptive"]["trace"]:
            o = t["optimum"]
            f = list(o["factors"].values())
            lines.append(f"{t['runs']:>4} {f[0]:>7.1f} {f[1]:>6.3f} {f[2]:>6.2f} "
                         f"{o['desirability']:>7.3f} {','.join(o['models'].values()):<20} "
                         f"{t['action']} ({t['reason']})")
        if "stopped" in doc["adaptive"]:
            lines.append(f"stopped: {doc['adaptive']['stopped']}: "
                         f"{doc['adaptive']['message']}")
    conf = doc.get("confirmation")
    if conf:
        lines += ["", f"{'way':<9} {'runs':>4} {'run core-s':>10} {'analysis cpu s':>14} "
                  f"{'rotor':>7} {'fwd':>6} {'clear':>6} {'pred D':>7} "
                  f"{'measured D (mean +- se, n)':>27} {'chop %':>14} {'power W':>14}"]
        for way, arm_key, cpu_key in (("bbd", "bbd", "analysis_cpu_s"),
                                      ("adaptive", "adaptive", "decide_cpu_s")):
            arm = doc[arm_key]
            at = conf["at"][way]
            f = list(conf["points"][way].values())
            lines.append(
                f"{way:<9} {arm['n_runs']:>4} "
                f"{arm['run_wall_s_sum']:>10.0f} {arm[cpu_key]:>14.1f} "
                f"{f[0]:>7.1f} {f[1]:>6.3f} {f[2]:>6.2f} {arm['optimum']['desirability']:>7.3f} "
                f"{at['d_mean']:>13.3f} +- {at['d_se']:.3f} ({len(at['d'])}) "
                f"{at['chopping_rate_mean']:>7.2f}+-{at['chopping_rate_se']:<5.2f} "
                f"{at['power_mean_mean']:>7.2f}+-{at['power_mean_se']:<5.2f}")
        p = conf.get("paired")
        if p:
            lines.append(f"paired by seed, D {p['of']}: {p['mean']:+.3f} +- {p['se']:.3f} "
                         f"over seeds {p['seeds']}")
    lines.append(f"simulations: {doc['simulations_asked']} asked, {doc['simulations_run']} "
                 f"run now, {doc['simulations_cached']} from the cache; wall "
                 f"{doc['wall_s']:.0f} s" + (" (PARTIAL)" if doc["partial"] else ""))
    return "\n".join(lines)


def _parse_limits(text: str | None) -> dict[str, tuple[float, float]] | None:
    if not text:
        return None
    out = {}
    for part in text.split(","):
        name, _, rng = part.partition("=")
        lo, _, hi = rng.partition(":")
        out[name.strip()] = (float(lo), float(hi))
    if set(out) != set(GOALS):
        raise SystemExit(f"--limits must give {sorted(GOALS)}")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.adaptive_dem",
                                 description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--work", type=Path, default=ROOT / "runs" / "adaptive_dem",
                    help="run directories and the cache of finished runs (resume)")
    ap.add_argument("--seeds", type=int, default=3, help="confirmation seeds per point")
    ap.add_argument("--budget", type=int, default=BUDGET, help="the adaptive study's budget")
    ap.add_argument("--jobs", type=int, default=2, help="simulations at once")
    ap.add_argument("--batch", type=int, default=1,
                    help="the adaptive loop's free slots (batch size)")
    ap.add_argument("--runs-cap", type=int, default=None,
                    help="stop after this many simulations (cached ones count)")
    ap.add_argument("--backend", choices=("liggghts", "surrogate"), default="liggghts")
    ap.add_argument("--limits", default=None,
                    help="fixed desirability limits, name=LO:HI,... (default: the "
                         "Box-Behnken's observed range)")
    ap.add_argument("--out", type=Path, default=RESULTS / "adaptive_dem.json")
    args = ap.parse_args(argv)
    args.work.mkdir(parents=True, exist_ok=True)
    doc = bench(args.work, seeds=args.seeds, budget=args.budget, jobs=args.jobs,
                batch=args.batch, backend=args.backend, cap=args.runs_cap,
                limits=_parse_limits(args.limits))
    print(_table(doc))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=1, default=float).replace("NaN", "null")
                        + "\n", encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
