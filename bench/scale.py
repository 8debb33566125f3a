"""Strong scaling of one chopper run on 1 and 2 MPI ranks, LIGGGHTS' own time breakdown, the
cost model fitted from the rates, and serial against MPI on every response.

    python -m bench.scale [--fidelity smoke] [--seeds 1 2 3] [--ranks 1 2] [--write-model]
    python -m bench.scale --fidelity study --window 1500 --seeds 1 2 --ranks 1 2

``--window STEPS`` runs each deck for its first STEPS steps only (``bench.dem``'s
truncation: the rest of the release loop and the final dump dropped): a fidelity whose
whole run does not fit on this machine (the study preset: 262,080 spheres, 4.4 million
steps) gets a measured rate and 2-rank share all the same. A window's particle-steps are
what LIGGGHTS reports per ``run`` (steps x atoms, every sphere resident from step 0 in the
default parked feed, as the model's particle-steps count them) and its time the loop time
of those runs, so set-up (reading 262,080 spheres and their bonds) is not in the rate; a
window run has no responses and is left out of the wall-time checks (its spec is the whole
run's).

For each seed the same run specification runs on every rank count (serial build for 1 rank,
MPI build with the width split for more). Printed: wall time, particle-steps/s, speedup and
the breakdown (pair, bond, neigh, comm, outpt, modify, other: the sum over the deck's
``run`` commands of LIGGGHTS' seconds; LIGGGHTS 3.8 prints a Modify row only under
``modify_timing on``, which a window's deck sets: in a whole run the fixes, the mesh walls
above all, are in Other); then the fitted model (solver/dem/cost.py) with each run's
predicted against measured wall time; then every scalar response, mean and standard
deviation over the seeds per rank count, with Welch's t. ``--write-model`` stores the model
in solver/dem/cost_model.json (what ``demdoe plan`` reads). JSON goes to bench/results/.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from bench.dem import log_timing, truncate_deck
from solver.dem.binary import liggghts_binary
from solver.dem.cost import MODEL_FILE, CostModel, estimate, fit
from solver.dem.model.plan import plan_run
from solver.dem.model.prepare import prepare_run
from solver.dem.model.spec import RunSpec, parse_spec
from solver.dem.parallel import decompose
from solver.dem.post.analyse import analyse
from solver.dem.runner import run_liggghts
from solver.dem.simulate import expected_particle_steps
from solver.errors import InputError

RESULTS = Path(__file__).resolve().parent / "results"


def breakdown(log_text: str) -> dict[str, float]:
    """Seconds per LIGGGHTS task, summed over every ``run`` of the log (``modify`` only where
    the deck says ``modify_timing on``, as a window's does; else the fixes are in other)."""
    tasks: dict[str, float] = log_timing(log_text)["tasks_s"]
    return tasks


def _spec(fidelity: str, seed: int, ranks: int, simulated_time_s: float | None) -> RunSpec:
    return RunSpec(rotor_speed_rpm=2000.0, forward_speed_m_s=1.0, clearance_cm=10.0,
                   fidelity=fidelity, seed=seed, cores=ranks,
                   simulated_time_s=simulated_time_s, dumps="none")


def one_run(spec: RunSpec, work: Path) -> dict[str, Any]:
    """The run as simulate() makes it, except that every ``run`` command of the deck prints
    LIGGGHTS' breakdown (``post yes``; the service's decks say ``post no``)."""
    run_dir = work / f"{spec.fidelity}-s{spec.seed}-n{spec.cores}"
    t0 = time.monotonic()
    prep = prepare_run(spec, run_dir)
    prep.deck.write_text(prep.deck.read_text().replace(" post no", " post yes"))
    ranks = decompose(prep.plan)
    outcome = run_liggghts(prep.deck, run_dir, timeout_s=3600,
                           binary=liggghts_binary(ranks.flavour), launcher=ranks.launcher())
    result = analyse(prep)
    wall = time.monotonic() - t0
    log = outcome.log_path.read_text(errors="replace")
    responses = {k: float(v) for k, v in result.items()
                 if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)}
    liggghts_s = outcome.wall_time_s
    steps = expected_particle_steps(prep.plan)
    return {"fidelity": spec.fidelity, "seed": spec.seed, "ranks": spec.cores, "wall_s": wall,
            "spec": spec.canonical(),
            "liggghts_s": liggghts_s, "particle_steps": steps,
            "particle_steps_per_s": steps / liggghts_s, "breakdown_s": breakdown(log),
            "responses": responses}


def window_run(spec: RunSpec, work: Path, steps: int) -> dict[str, Any]:
    """The run's first ``steps`` steps on its ranks (the same decomposition and binary as a
    whole run), timed by LIGGGHTS' loop times: particle-steps, seconds and breakdown of the
    window alone. ``particle_steps`` and ``liggghts_s`` are the window's, so :func:`fit`
    takes its rate and share as it takes a whole run's."""
    run_dir = work / f"{spec.fidelity}-s{spec.seed}-n{spec.cores}-w{steps}"
    t0 = time.monotonic()
    prep = prepare_run(spec, run_dir)
    text, ran = truncate_deck(prep.deck.read_text(), steps)
    deck = run_dir / "in.window"
    deck.write_text(text)
    ranks = decompose(prep.plan)
    outcome = run_liggghts(deck, run_dir, timeout_s=7200, binary=liggghts_binary(ranks.flavour),
                           launcher=ranks.launcher(), log_name="log.window")
    log = outcome.log_path.read_text(errors="replace")
    timing = log_timing(log)
    segments = [sg for sg in timing["segments"] if sg[1] > 0]
    loop_s = sum(t for t, _, _ in segments)
    window_ps = float(sum(st * atoms for _, st, atoms in segments))
    if ran < steps or loop_s <= 0:
        raise SystemExit(f"{run_dir}: the window ran {ran} of {steps} steps")
    return {"fidelity": spec.fidelity, "seed": spec.seed, "ranks": spec.cores,
            "wall_s": time.monotonic() - t0, "spec": spec.canonical(), "window_steps": ran,
            "setup_s": outcome.wall_time_s - loop_s, "liggghts_s": loop_s,
            "particle_steps": window_ps, "particle_steps_per_s": window_ps / loop_s,
            "ms_per_step": 1000.0 * loop_s / ran,
            "whole_run_particle_steps": expected_particle_steps(prep.plan),
            "breakdown_s": timing["tasks_s"], "fixes_s": timing["fixes_s"], "responses": {}}


def past_run(run_dir: Path) -> dict[str, Any]:
    """A completed run made elsewhere (``demdoe simulate``, the service, a cluster), from its
    result.json: the same record as :func:`one_run` (no breakdown if its deck had
    ``post no``)."""
    doc = json.loads((run_dir / "result.json").read_text())
    if doc.get("status") != "completed":
        raise SystemExit(f"{run_dir}: not a completed run")
    spec = parse_spec(doc["spec"])
    t = doc["timings"]
    steps = expected_particle_steps(plan_run(spec))
    log = (run_dir / "log.liggghts").read_text(errors="replace")
    return {"fidelity": spec.fidelity, "seed": spec.seed,
            "ranks": int(doc.get("parallel", {}).get("ranks", 1)), "spec": doc["spec"],
            "wall_s": t["prepare_s"] + t["liggghts_s"] + t["post_s"],
            "liggghts_s": t["liggghts_s"], "particle_steps": steps,
            "particle_steps_per_s": steps / t["liggghts_s"], "breakdown_s": breakdown(log),
            "responses": {k: float(v) for k, v in doc["responses"].items()
                          if isinstance(v, int | float) and not isinstance(v, bool)
                          and math.isfinite(v)},
            "from": str(run_dir)}


def _check(r: dict[str, Any], model: CostModel) -> dict[str, Any]:
    pred = estimate(parse_spec(r["spec"]), model, r["ranks"]).wall_s
    return {"fidelity": r["fidelity"], "seed": r["seed"], "ranks": r["ranks"],
            "predicted_s": pred, "measured_s": r["wall_s"],
            "error_pct": 100.0 * (pred - r["wall_s"]) / r["wall_s"]}


def prediction_checks(runs: list[dict[str, Any]], model: CostModel) -> list[dict[str, Any]]:
    """Each whole run's predicted against measured wall time, by the model fitted on all of
    them (a window is not a whole run: its time says nothing of the whole run's wall)."""
    return [_check(r, model) for r in runs if "window_steps" not in r]


def held_out_checks(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Each seed's runs predicted by a model fitted without that seed (a planned run is one
    the model has not seen; in-sample errors flatter it). Empty with fewer than two seeds."""
    seeds = sorted({r["seed"] for r in runs})
    out: list[dict[str, Any]] = []
    if len(seeds) < 2:
        return out
    for seed in seeds:
        rest = [r for r in runs if r["seed"] != seed]
        try:
            model = fit(rest, source=f"without seed {seed}")
        except InputError:
            continue
        out += [_check(r, model) for r in runs if r["seed"] == seed
                and r["fidelity"] in model.rates and "window_steps" not in r]
    return out


def totals(checks: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Predicted against measured summed over the runs of each fidelity and rank count: what
    a plan of those runs back to back would have said of their total."""
    groups = sorted({(c["fidelity"], c["ranks"]) for c in checks})
    out = []
    for fid, n in groups:
        group = [c for c in checks if c["fidelity"] == fid and c["ranks"] == n]
        pred = sum(c["predicted_s"] for c in group)
        meas = sum(c["measured_s"] for c in group)
        out.append({"fidelity": fid, "ranks": n, "runs": len(group), "predicted_s": pred,
                    "measured_s": meas, "error_pct": 100.0 * (pred - meas) / meas})
    return out


def _print_checks(checks: list[dict[str, Any]], held_out: list[dict[str, Any]]) -> None:
    for label, rows in (("fitted on all runs", checks),
                        ("each seed held out of the fit", held_out)):
        if not rows:
            continue
        worst = max(abs(c["error_pct"]) for c in rows)
        print(f"predicted vs measured wall, {label}: worst run {worst:.1f} % over {len(rows)} "
              f"runs ({'within' if worst <= 25 else 'outside'} 25 %)")
        for t in totals(rows):
            print(f"  {t['fidelity']} on {t['ranks']} rank(s), {t['runs']} runs in all: "
                  f"predicted {t['predicted_s']:.1f} s, measured {t['measured_s']:.1f} s "
                  f"({t['error_pct']:+.1f} %)")


def welch_t(a: list[float], b: list[float]) -> float | None:
    if len(a) < 2 or len(b) < 2:
        return None
    va, vb = statistics.variance(a), statistics.variance(b)
    se = math.sqrt(va / len(a) + vb / len(b))
    if se == 0.0:
        return 0.0 if statistics.mean(a) == statistics.mean(b) else math.inf
    return (statistics.mean(a) - statistics.mean(b)) / se


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.scale", description=__doc__)
    p.add_argument("--fidelity", nargs="+", default=["smoke"])
    p.add_argument("--seeds", type=int, nargs="*", default=[1, 2, 3])
    p.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    p.add_argument("--simulated-time", type=float, default=None, help="override, s")
    p.add_argument("--window", type=int, default=None, metavar="STEPS",
                   help="run only each deck's first STEPS steps (rate and share of a fidelity "
                   "too large to run whole here)")
    p.add_argument("--work", type=Path, default=None, help="keep run directories here")
    p.add_argument("--from-runs", type=Path, nargs="*", default=[],
                   help="completed run directories made elsewhere, added to the fit")
    p.add_argument("--from-json", type=Path, nargs="*", default=[],
                   help="runs of earlier bench.scale outputs, added to the fit")
    p.add_argument("--write-model", action="store_true", help="update " + MODEL_FILE.name)
    p.add_argument("--out", type=Path, default=RESULTS / "scale.json")
    args = p.parse_args(argv)
    work = args.work or Path(tempfile.mkdtemp(prefix="demdoe-scale-"))
    runs = [past_run(d) for d in args.from_runs]
    for path in args.from_json:
        for r in json.loads(path.read_text())["runs"]:
            r.setdefault("spec", _spec(r["fidelity"], r["seed"], r["ranks"], None).canonical())
            runs.append(r)
    for fid in args.fidelity:
        for seed in args.seeds:
            for n in args.ranks:
                spec = _spec(fid, seed, n, args.simulated_time)
                runs.append(window_run(spec, work, args.window) if args.window
                            else one_run(spec, work))
                r = runs[-1]
                print(f"{fid} seed {seed} ranks {n}: {r['liggghts_s']:.1f} s, "
                      f"{r['particle_steps_per_s']:.3g} particle-steps/s", flush=True)

    print(f"\n{'fidelity':<8} {'seed':>4} {'ranks':>5} {'wall s':>8} {'ps/s':>9} "
          f"{'speedup':>7}  breakdown s (pair bond neigh comm outpt modify other)")
    for r in runs:
        base = [x for x in runs if x["fidelity"] == r["fidelity"] and x["seed"] == r["seed"]
                and x["ranks"] == 1]
        speedup = base[0]["liggghts_s"] / r["liggghts_s"] if base else float("nan")
        b = r["breakdown_s"]
        parts = " ".join(f"{b.get(k, 0.0):6.1f}" for k in
                         ("pair", "bond", "neigh", "comm", "outpt", "modify", "other"))
        print(f"{r['fidelity']:<8} {r['seed']:>4} {r['ranks']:>5} {r['liggghts_s']:>8.1f} "
              f"{r['particle_steps_per_s']:>9.3g} {speedup:>7.2f}  {parts}")

    windows = sorted({(r["fidelity"], r["window_steps"]) for r in runs if "window_steps" in r})
    windowed = "".join(f", {fid} from its first {steps} steps" for fid, steps in windows)
    model = fit(runs, source=f"python -m bench.scale on {len(runs)} runs{windowed}, "
                f"{time.strftime('%Y-%m-%d', time.gmtime())}")
    shares = ", ".join(f"{k} {a:.3f} (S(2) = {model.speedup(2, k):.2f})"
                       for k, a in model.serial_fractions.items()) or "none measured"
    print(f"\nmodel: rates {model.rates}, serial fractions: {shares}; "
          f"overhead {model.overhead_s:.2f} s")
    checks = prediction_checks(runs, model)
    held_out = held_out_checks(runs)
    _print_checks(checks, held_out)

    agreement = []
    rank_counts = sorted({r["ranks"] for r in runs})
    for fid in sorted({r["fidelity"] for r in runs}):
        names = sorted(set.intersection(*(set(r["responses"]) for r in runs
                                          if r["fidelity"] == fid)))
        print(f"\n{fid}: response, then mean +- sd over seeds per rank count, Welch t")
        for name in names:
            row: dict[str, Any] = {"fidelity": fid, "response": name}
            groups = {n: [r["responses"][name] for r in runs
                          if r["fidelity"] == fid and r["ranks"] == n] for n in rank_counts}
            for n, vals in groups.items():
                row[f"mean_{n}"] = statistics.mean(vals) if vals else None
                row[f"sd_{n}"] = statistics.stdev(vals) if len(vals) > 1 else None
            t = welch_t(groups[rank_counts[0]], groups[rank_counts[-1]])
            row["welch_t"] = t
            agreement.append(row)
            cells = "  ".join(f"{row[f'mean_{n}'] or 0:.4g} +- {row[f'sd_{n}'] or 0:.2g}"
                              for n in rank_counts)
            print(f"  {name:<32} {cells}  t {t if t is None else round(t, 2)}")

    out = {"runs": runs, "model": model.as_dict(), "prediction": checks,
           "prediction_held_out": held_out, "totals": totals(checks),
           "totals_held_out": totals(held_out), "agreement": agreement}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    print(f"\nwrote {args.out}")
    if args.write_model:
        MODEL_FILE.write_text(json.dumps(model.as_dict(), indent=2) + "\n")
        print(f"wrote {MODEL_FILE}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
