"""Benchmark: how many simulations an adaptive study needs against the 17-run Box-Behnken.

Three problems, each in three factors:

- ``reference``: the truth is the reference study's two quadratic models (fitted to its 17
  published runs), observed with Gaussian noise at the study's pure-error level (the
  standard deviation of its 5 centre replicates, per response), with the study's own
  desirability limits and importances;
- ``hartmann3``: the Hartmann 3-D function (minimise; global minimum -3.86278), noise-free;
- ``rosenbrock3``: the Rosenbrock function on [-2, 2]^3 (minimise; minimum 0 at (1, 1, 1)),
  noise-free.

For each seed both ways are simulated: the Box-Behnken study (17 runs, 5 centre points,
quadratic fit, the desirability optimum) and the adaptive study (``design: {type: adaptive,
budget: 17}``, an 8-run Latin hypercube, then one run at a time, batch size 1, until the
stopping rule or the budget). A study's optimum is judged by the *true* overall
desirability at its recommended setting. "Runs to 1 %" is the first number of runs after
which the adaptive recommendation's true D is within 1 % of the true optimum's D*; the
Box-Behnken reaches it at 17 runs or never.

    .venv/bin/python -m bench.adaptive [--seeds 50] [--problems reference,hartmann3,...]
                                       [--initial lhs|factorial]
                                       [--placement ei|alternate|quad_d|quad_i]
                                       [--out bench/results/adaptive.json]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import multiprocessing
import statistics
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from solver import pipeline
from solver.adaptive import Observation, decide
from solver.adaptive.choice import DEFAULT_OPTIMUM_RULE, DEFAULT_RULE, RULES, Rule
from solver.adaptive.loop import PLACEMENTS, Cache, Placement
from solver.backends.surrogate import SurrogateBackend
from solver.data import read_results
from solver.data.results import ResultsTable
from solver.design import build_design
from solver.design.bbd import box_behnken_points
from solver.design.coding import to_actual
from solver.errors import ModelError
from solver.optimize.constraints import to_coded_constraints
from solver.optimize.models import ResponseModels
from solver.optimize.search import desirability_search
from solver.optimize.surrogate import IntervalKind
from solver.rsm.pure_error import pure_error
from solver.study import load_study, study_from_mapping
from solver.study.schema import Study

ROOT = Path(__file__).resolve().parent.parent
BUDGET = 17
WITHIN = 0.01
GOAL_RUNS = 12  # the goal: within 1 % by this many runs (median)

Truth = Callable[[NDArray[np.float64]], NDArray[np.float64]]  # coded (n, k) -> (n, responses)


@dataclass(frozen=True)
class Problem:
    name: str
    study: Study  # a Box-Behnken study (the comparison), with the responses' goals
    truth: Truth
    noise_sd: tuple[float, ...]


class _TruthModel:
    """A noiseless truth as a Surrogate, to find D* and judge recommendations."""

    def __init__(self, name: str, column: int, truth: Truth):
        self.name, self._col, self._truth = name, column, truth

    def predict(self, x_coded: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(self._truth(np.atleast_2d(x_coded))[:, self._col], dtype=float)

    def interval(self, x_coded: NDArray[np.float64], *, kind: IntervalKind = "prediction",
                 confidence: float = 0.95, m: int = 1
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        y = self.predict(x_coded)
        return y, y


def _truth_models(p: Problem) -> ResponseModels:
    sur = [_TruthModel(r.name, i, p.truth) for i, r in enumerate(p.study.responses)]
    return ResponseModels.from_study(p.study, sur, {})


def true_d(p: Problem, coded: NDArray[np.float64]) -> float:
    m = _truth_models(p)
    return float(m.overall_d(m.predict(np.atleast_2d(coded)))[0])


def true_optimum_point(p: Problem) -> tuple[float, NDArray[np.float64]]:
    """D* and where it is (coded)."""
    cons = to_coded_constraints(p.study.optimizer.constraints, p.study.factors)
    best = desirability_search(_truth_models(p), cons, starts=60, seed=0, top=1).solutions[0]
    return float(best.desirability), np.array([best.factors_coded[f.name]
                                               for f in p.study.factors])


def true_optimum(p: Problem) -> float:
    return true_optimum_point(p)[0]


def oracle(problems: list[str], seeds: int) -> dict[str, Any]:
    """The reference of :func:`oracle_local` at the goal's and the Box-Behnken's run counts."""
    out: dict[str, Any] = {}
    for name in problems:
        p = PROBLEMS[name]()
        d_star, at = true_optimum_point(p)
        row: dict[str, Any] = {"d_star": d_star, "optimum_coded": at.tolist()}
        for runs in (GOAL_RUNS, BUDGET):
            with threadpool_limits(limits=1, user_api="blas"):
                ds = [oracle_local(p, seed, at, runs) for seed in range(seeds)]
            row[f"runs_{runs}"] = {"within_1pct": sum(d >= (1 - WITHIN) * d_star for d in ds),
                                   "median_true_d": statistics.median(ds)}
        out[name] = row
    return out


def _reference() -> Problem:
    study = load_study(ROOT / "examples" / "reference_study.yaml")
    table = read_results(ROOT / "examples" / "reference_bbd_results.csv", study)
    doc = study.model_dump(mode="json", exclude_unset=True)
    doc["simulation"] = {"backend": "surrogate",
                         "results_csv": str(ROOT / "examples" / "reference_bbd_results.csv")}
    backend = SurrogateBackend.from_study(study_from_mapping(doc))
    names = [f.name for f in study.factors]

    def truth(x: NDArray[np.float64]) -> NDArray[np.float64]:
        act = to_actual(x, study.factors)
        rows = [backend.predict(dict(zip(names, a.tolist(), strict=True))) for a in act]
        return np.array([[row[r.name] for r in study.responses] for row in rows])

    sds = []
    for r in study.responses:
        pe = pure_error(table.coded, table.responses[r.name])
        sds.append(math.sqrt(pe.mean_sq))
    return Problem("reference", study, truth, tuple(sds))


def _function_study(name: str, low: float, high: float, lower: float, upper: float) -> Study:
    return study_from_mapping({
        "name": name,
        "factors": [{"name": f"x{i + 1}", "low": low, "high": high} for i in range(3)],
        "design": {"type": "box_behnken", "center_points": 5, "seed": 1},
        "responses": [{"name": "f", "goal": "minimize", "lower": lower, "upper": upper}],
        "model": {"order": "quadratic"},
    })


_H_A = np.array([[3.0, 10, 30], [0.1, 10, 35], [3.0, 10, 30], [0.1, 10, 35]])
_H_P = 1e-4 * np.array([[3689, 1170, 2673], [4699, 4387, 7470], [1091, 8732, 5547],
                        [381, 5743, 8828]])
_H_C = np.array([1.0, 1.2, 3.0, 3.2])


def hartmann3(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """Hartmann 3-D on [0, 1]^3 (Dixon & Szego 1978): minimum -3.86278 at
    (0.114614, 0.555649, 0.852547)."""
    inner = np.sum(_H_A[None, :, :] * (u[:, None, :] - _H_P[None, :, :]) ** 2, axis=2)
    return np.asarray(-np.sum(_H_C[None, :] * np.exp(-inner), axis=1), dtype=float)


def rosenbrock(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.asarray(np.sum(100.0 * (v[:, 1:] - v[:, :-1] ** 2) ** 2
                             + (1.0 - v[:, :-1]) ** 2, axis=1), dtype=float)


def _hartmann() -> Problem:
    study = _function_study("hartmann3", 0.0, 1.0, -3.86278, 0.0)
    return Problem("hartmann3", study,
                   lambda x: hartmann3((np.atleast_2d(x) + 1.0) / 2.0)[:, None], (0.0,))


def _rosenbrock() -> Problem:
    study = _function_study("rosenbrock3", -2.0, 2.0, 0.0, 400.0)
    return Problem("rosenbrock3", study, lambda x: rosenbrock(2.0 * np.atleast_2d(x))[:, None],
                   (0.0,))


PROBLEMS: dict[str, Callable[[], Problem]] = {
    "reference": _reference, "hartmann3": _hartmann, "rosenbrock3": _rosenbrock,
}


def _observe(p: Problem, x: NDArray[np.float64], rng: np.random.Generator
             ) -> NDArray[np.float64]:
    y = p.truth(np.atleast_2d(x))
    return np.asarray(y + rng.normal(0.0, 1.0, y.shape) * np.array(p.noise_sd), dtype=float)


def rsm_true_d(p: Problem, coded: NDArray[np.float64], y: NDArray[np.float64],
               study: Study | None = None) -> float:
    """True D at the desirability optimum of the project's quadratic fit to runs ``coded``."""
    study = study or p.study
    actual = to_actual(coded, study.factors)
    table = ResultsTable([str(i + 1) for i in range(len(coded))], actual, coded,
                         {r.name: y[:, i] for i, r in enumerate(study.responses)})
    study = study.model_copy(update={"model": study.model.model_copy(
        update={"order": study.model.order.__class__("quadratic")})})
    analysis = pipeline.analyze(study, table)
    opt = pipeline.optimize(study, table, analysis)["optimum"]
    return true_d(p, np.array([opt["factors_coded"][f.name] for f in study.factors]))


def run_bbd(p: Problem, seed: int) -> float:
    """True D at the Box-Behnken study's optimum (17 noisy runs, quadratic fit)."""
    rng = np.random.default_rng(10_000 + seed)
    design = build_design(p.study)
    return rsm_true_d(p, design.coded, _observe(p, design.coded, rng))


def oracle_local(p: Problem, seed: int, optimum: NDArray[np.float64], runs: int,
                 half_width: float = 0.5) -> float:
    """An informed-placement reference (not a proven bound): a Box-Behnken (its first
    ``runs`` - 1 edge points and centre points up to ``runs``) of half the width, drawn
    *around the true optimum* as far as the box allows, fitted and optimised as the
    Box-Behnken is. It knows where the optimum is: what one informed placement of ``runs``
    runs reaches at the problem's noise."""
    rng = np.random.default_rng(30_000 + seed)
    edge = box_behnken_points(len(p.study.factors))
    n_edge = min(len(edge), runs - 1)
    pts = np.vstack([edge[:n_edge], np.zeros((runs - n_edge, edge.shape[1]))])
    centre = np.clip(optimum, -1.0 + half_width, 1.0 - half_width)
    coded = centre[None, :] + half_width * pts
    return rsm_true_d(p, coded, _observe(p, coded, rng), adaptive_study(p, seed))


INITIAL = {"lhs": None, "factorial": {"type": "factorial", "center_points": 1}}


def adaptive_study(p: Problem, seed: int, batch: int = 1, initial: str = "lhs") -> Study:
    doc = p.study.model_dump(mode="json", exclude_unset=True)
    doc["design"] = {"type": "adaptive", "budget": BUDGET, "seed": seed,
                     "max_batch": batch}
    if INITIAL[initial] is not None:
        doc["design"]["initial"] = INITIAL[initial]
    return study_from_mapping(doc)


def run_adaptive(p: Problem, seed: int, d_star: float, batch: int = 1,
                 initial: str = "lhs", placement: Placement = "ei",
                 rule: Rule = DEFAULT_RULE, optimum_rule: Rule = DEFAULT_OPTIMUM_RULE
                 ) -> dict[str, Any]:
    study = adaptive_study(p, seed, batch, initial)
    rng = np.random.default_rng(20_000 + seed)
    x0 = build_design(study).coded
    y0 = _observe(p, x0, rng)
    names = [r.name for r in study.responses]
    obs = [Observation(tuple(x), dict(zip(names, y.tolist(), strict=True)), 0)
           for x, y in zip(x0, y0, strict=True)]
    cache: Cache = {}
    trace: list[tuple[int, float]] = []
    b = 0
    while True:
        dec = decide(study, obs, spent=len(obs), free=batch, cache=cache, placement=placement,
                     rule=rule, optimum_rule=optimum_rule)
        assert dec.optimum is not None
        trace.append((len(obs), true_d(p, dec.optimum.coded)))
        if dec.action == "stop":
            break
        b += 1
        ys = _observe(p, dec.points, rng)
        obs += [Observation(tuple(x), dict(zip(names, y.tolist(), strict=True)), b)
                for x, y in zip(dec.points, ys, strict=True)]
    ok = [d >= (1 - WITHIN) * d_star for _, d in trace]
    reached = next((n for (n, _), hit in zip(trace, ok, strict=True) if hit), None)
    # stricter: the first n from which every later recommendation stays within 1 %
    stays = next((trace[i][0] for i in range(len(trace)) if all(ok[i:])), None)
    at_goal = [d for n, d in trace if n <= GOAL_RUNS][-1]  # a study stopped at n keeps it
    return {"runs": len(obs), "reason": dec.reason, "final_true_d": trace[-1][1],
            **_decomposition(p, obs, names),
            "runs_to_1pct": reached, "runs_to_stay_1pct": stays,
            "true_d_at_goal": at_goal, "within_1pct_at_goal": at_goal >= (1 - WITHIN) * d_star,
            "models": dec.optimum.models if dec.optimum is not None else {},
            "trace": trace}


def _decomposition(p: Problem, obs: list[Observation], names: list[str]) -> dict[str, float]:
    """Where the loss lies, after ``GOAL_RUNS`` runs and at the end: ``best_placed`` is the
    best true D among the runs the loop placed (what a perfect recommender would get from
    them: the placement's share), ``quadratic`` the true D at the optimum of the project's
    quadratic fit to the loop's own runs, analysed as the Box-Behnken is (the surrogate
    choice's share, against the loop's own recommendation)."""
    x = np.array([o.coded for o in obs], dtype=float)
    y = np.array([[o.values[n] for n in names] for o in obs], dtype=float)
    placed = [true_d(p, row[None, :]) for row in x]
    out: dict[str, float] = {}
    for tag, n in (("at_goal", min(GOAL_RUNS, len(obs))), ("final", len(obs))):
        out[f"best_placed_true_d_{tag}"] = float(max(placed[:n]))
        try:
            out[f"quadratic_true_d_{tag}"] = rsm_true_d(p, x[:n], y[:n])
        except ModelError:  # e.g. a 2^k factorial and a few runs: no estimate of the squares
            out[f"quadratic_true_d_{tag}"] = math.nan
    return out


def _median(values: Iterable[float]) -> float:
    """The median of the values that are not NaN (NaN if none is)."""
    kept = [v for v in values if not math.isnan(v)]
    return statistics.median(kept) if kept else math.nan


_PROBLEM_CACHE: dict[str, tuple[Problem, float]] = {}


def _problem(name: str) -> tuple[Problem, float]:
    if name not in _PROBLEM_CACHE:
        p = PROBLEMS[name]()
        _PROBLEM_CACHE[name] = (p, true_optimum(p))
    return _PROBLEM_CACHE[name]


def _seed_row(job: tuple[str, int, str, Placement, Rule, Rule]) -> dict[str, Any]:
    name, seed, initial, placement, rule, optimum_rule = job
    p, d_star = _problem(name)
    with threadpool_limits(limits=1, user_api="blas"):
        c0 = time.process_time()
        d_bbd = run_bbd(p, seed)
        ad = run_adaptive(p, seed, d_star, initial=initial, placement=placement, rule=rule,
                          optimum_rule=optimum_rule)
    return {"seed": seed, "bbd_true_d": d_bbd,
            "bbd_within_1pct": d_bbd >= (1 - WITHIN) * d_star, **ad,
            "cpu_s": time.process_time() - c0}


def bench(problems: list[str], seeds: int, workers: int = 1,
          rows_file: Path | None = None, initial: str = "lhs",
          placement: Placement = "ei", rule: Rule = DEFAULT_RULE,
          optimum_rule: Rule = DEFAULT_OPTIMUM_RULE, first_seed: int = 0) -> dict[str, Any]:
    out: dict[str, Any] = {"budget": BUDGET, "within": WITHIN, "goal_runs": GOAL_RUNS,
                           "initial": initial, "placement": placement, "choice": rule,
                           "optimum_choice": optimum_rule,
                           "seeds": seeds, "first_seed": first_seed, "workers": workers,
                           "problems": {}}
    for name in problems:
        p, d_star = _problem(name)
        t0 = time.perf_counter()
        jobs = [(name, seed, initial, placement, rule, optimum_rule)
                for seed in range(first_seed, first_seed + seeds)]
        rows = []
        done: Iterator[dict[str, Any]]
        with contextlib.ExitStack() as stack:
            if workers > 1:
                pool = stack.enter_context(multiprocessing.get_context("fork").Pool(workers))
                done = pool.imap_unordered(_seed_row, jobs, chunksize=1)
            else:
                done = map(_seed_row, jobs)
            for row in done:  # each seed's row as it is done: a long run leaves what it did
                rows.append(row)
                if rows_file is not None:
                    with rows_file.open("a", encoding="utf-8") as fh:
                        fh.write(json.dumps({"problem": name, **row}, default=float) + "\n")
        rows.sort(key=lambda r: int(r["seed"]))
        reached = [r["runs_to_1pct"] for r in rows if r["runs_to_1pct"] is not None]
        needed = [r["runs_to_1pct"] if r["runs_to_1pct"] is not None else math.inf
                  for r in rows]
        out["problems"][name] = {
            "d_star": d_star, "noise_sd": list(p.noise_sd),
            "adaptive_median_runs_to_1pct": statistics.median(needed),
            "adaptive_reached_1pct": len(reached),
            "adaptive_median_runs_used": statistics.median(r["runs"] for r in rows),
            "adaptive_stopped_stable": sum(r["reason"] == "stable" for r in rows),
            "bbd_reached_1pct": sum(r["bbd_within_1pct"] for r in rows),
            "adaptive_at_least_as_good": sum(r["final_true_d"] >= r["bbd_true_d"] for r in rows),
            "median_true_d_adaptive": statistics.median(r["final_true_d"] for r in rows),
            "median_true_d_bbd": statistics.median(r["bbd_true_d"] for r in rows),
            "adaptive_within_1pct_at_goal": sum(r["within_1pct_at_goal"] for r in rows),
            "median_true_d_adaptive_at_goal": statistics.median(
                r["true_d_at_goal"] for r in rows),
            "adaptive_median_runs_to_stay_1pct": statistics.median(
                r["runs_to_stay_1pct"] if r["runs_to_stay_1pct"] is not None else math.inf
                for r in rows),
            **{f"median_{key}": _median(r[key] for r in rows) for key in (
                "best_placed_true_d_at_goal", "best_placed_true_d_final",
                "quadratic_true_d_at_goal", "quadratic_true_d_final")},
            # a NaN (no quadratic fit) counts as not at least as good
            "quadratic_at_least_as_good": sum(r["quadratic_true_d_final"] >= r["bbd_true_d"]
                                              for r in rows),
            "wall_s": time.perf_counter() - t0, "cpu_s": sum(r["cpu_s"] for r in rows),
            "rows": rows,
        }
    return out


def _table(doc: dict[str, Any]) -> str:
    lines = [f"{'problem':<12} {'D*':>7} {'seeds':>5} {'AD runs->1%':>11} {'AD stays':>8} "
             f"{'AD reach':>8} {'AD@' + str(GOAL_RUNS):>6} "
             f"{'AD used':>7} {'stable':>6} {'BBD reach':>9} {'AD>=BBD':>7} "
             f"{'med D AD':>8} {'D AD@' + str(GOAL_RUNS):>8} {'med D BBD':>9} {'cpu s':>6}"]
    n = doc["seeds"]
    for name, r in doc["problems"].items():
        med, stay = r["adaptive_median_runs_to_1pct"], r["adaptive_median_runs_to_stay_1pct"]
        lines.append(
            f"{name:<12} {r['d_star']:>7.4f} {n:>5d} "
            f"{'>' + str(BUDGET) if med == math.inf else f'{med:g}':>11} "
            f"{'>' + str(BUDGET) if stay == math.inf else f'{stay:g}':>8} "
            f"{r['adaptive_reached_1pct']:>8d} {r['adaptive_within_1pct_at_goal']:>6d} "
            f"{r['adaptive_median_runs_used']:>7g} "
            f"{r['adaptive_stopped_stable']:>6d} {r['bbd_reached_1pct']:>9d} "
            f"{r['adaptive_at_least_as_good']:>7d} {r['median_true_d_adaptive']:>8.4f} "
            f"{r['median_true_d_adaptive_at_goal']:>8.4f} "
            f"{r['median_true_d_bbd']:>9.4f} {r['cpu_s']:>6.0f}")
    lines += ["", "median true D after 12 / 17 runs: the loop's recommendation, the best run "
              "it placed, the quadratic fit to its runs; and the BBD's",
              f"{'problem':<12} {'loop rec':>13} {'best placed':>13} {'quad of runs':>13} "
              f"{'quad>=BBD':>9} {'BBD':>7}"]
    for name, r in doc["problems"].items():
        lines.append(
            f"{name:<12} {r['median_true_d_adaptive_at_goal']:>6.4f}/"
            f"{r['median_true_d_adaptive']:.4f} "
            f"{r['median_best_placed_true_d_at_goal']:>6.4f}/"
            f"{r['median_best_placed_true_d_final']:.4f} "
            f"{r['median_quadratic_true_d_at_goal']:>6.4f}/"
            f"{r['median_quadratic_true_d_final']:.4f} "
            f"{r['quadratic_at_least_as_good']:>9d} {r['median_true_d_bbd']:>7.4f}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=50)
    ap.add_argument("--first-seed", type=int, default=0,
                    help="seeds first-seed .. first-seed + seeds - 1 (to add seeds to a run)")
    ap.add_argument("--problems", default=",".join(PROBLEMS))
    ap.add_argument("--workers", type=int, default=1,
                    help="processes over the seeds (the machine is shared: keep it small)")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "adaptive.json")
    ap.add_argument("--rows", type=Path, default=None,
                    help="append each seed's row to this JSON-lines file as it is done")
    ap.add_argument("--initial", choices=sorted(INITIAL), default="lhs",
                    help="the adaptive study's initial design: the default Latin hypercube "
                         "(2k + 2 runs) or the 2^k factorial with one centre point")
    ap.add_argument("--placement", choices=PLACEMENTS, default="ei",
                    help="the adaptive study's picks: all by the acquisition (what a study "
                         "does), every other one D-optimal for the quadratic (alternate), "
                         "or, while every placing surrogate is the quadratic, its D-optimal "
                         "augmentation (quad_d) or its local I-optimal one around the "
                         "predicted optimum (quad_i)")
    ap.add_argument("--choice", choices=RULES, default=DEFAULT_RULE,
                    help="how each response's surrogate is chosen (solver.adaptive.choice): "
                         "what a study does is the default")
    ap.add_argument("--optimum-choice", choices=RULES, default=DEFAULT_OPTIMUM_RULE,
                    help="the rule for the surrogates the optimum (recommendation) is found "
                         "on; --choice's surrogates place the runs")
    ap.add_argument("--oracle", action="store_true",
                    help="only the informed-placement reference: a quadratic fit to runs "
                         "placed around the true optimum (it knows where that is), "
                         "at 12 and 17 runs")
    args = ap.parse_args(argv)
    problems = [p.strip() for p in args.problems.split(",") if p.strip()]
    unknown = sorted(set(problems) - set(PROBLEMS))
    if unknown:
        ap.error(f"unknown problems {unknown}; one of {sorted(PROBLEMS)}")
    if args.oracle:
        bound = oracle(problems, args.seeds)
        print(f"{'problem':<12} {'D*':>7} {'seeds':>5} {'within 1% @12':>13} "
              f"{'@17':>4} {'med D @12':>9} {'@17':>7}")
        for name, r in bound.items():
            a, b = r[f"runs_{GOAL_RUNS}"], r[f"runs_{BUDGET}"]
            print(f"{name:<12} {r['d_star']:>7.4f} {args.seeds:>5d} {a['within_1pct']:>13d} "
                  f"{b['within_1pct']:>4d} {a['median_true_d']:>9.4f} "
                  f"{b['median_true_d']:>7.4f}")
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"seeds": args.seeds, "oracle": bound}, indent=1)
                            + "\n", encoding="utf-8")
        print(f"wrote {args.out}")
        return 0
    doc = bench(problems, args.seeds, max(args.workers, 1), args.rows, args.initial,
                args.placement, args.choice, args.optimum_choice, args.first_seed)
    print(_table(doc))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    clean = json.loads(json.dumps(doc, default=float).replace("Infinity", "null"))
    args.out.write_text(json.dumps(clean, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
