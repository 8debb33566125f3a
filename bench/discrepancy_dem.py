"""The discrepancy workflow on the DEM model at smoke fidelity, bounded in LIGGGHTS runs.

"Measured" data are DEM runs with an effect switched on (or none) at seeds 101-102, which
the workflow never sees; it runs the study's model on seeds 1-2. Every (setting, seed,
effects) is one smoke run in ``--work`` named by its specification's key
(solver/discrepancy/dem.py), so the signatures are simulated once and reused by every
trial, and a re-run of the bench resumes where the last one stopped.

Two modes, one code path (:func:`trial`):

- default: the one bounded trial of 2026-12-21: blade wear hidden at 30 mm at two settings,
  blade wear the only candidate (its signature at 30 mm), nothing held out;
- ``--matrix``: the confusion matrix. First the *screen*: each switch whose effect at smoke
  fidelity is not already known (docs/device-record.md, tests/dem/test_device_physics.py)
  has its signature simulated at the two training settings, paired by seed with the
  study's model; a switch is *measurable* when its paired change in some response differs
  from 0 at p < 0.05 (t test, 2 settings x 2 seeds). These are the very runs the workflow's
  signatures are, so the screen costs nothing extra. Then one trial per measurable switch
  (and the mis-set existing parameter, if the screen sees it) hidden at a strength the
  candidates were not simulated at, plus the null case, each
  investigated with ALL measurable switches and the mis-set existing parameter
  (``bond_strength``) as candidates, at three settings of which one is held out.

Prints a table and writes the JSON (default bench/results/discrepancy_dem[_matrix].json):

    nice -n 10 .venv/bin/python -m bench.discrepancy_dem [--matrix] [--work DIR] [--out FILE]
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import stats

from solver.discrepancy import Options, investigate, measured_from_text
from solver.discrepancy.dem import CANDIDATES, DemEffects
from solver.discrepancy.simulator import Candidate
from solver.discrepancy.workflow import holdout_groups
from solver.study import study_from_mapping
from solver.study.schema import Study

ROOT = Path(__file__).resolve().parent.parent
DOC = {
    "name": "smoke-discrepancy-bench",
    "factors": [{"name": "rotor_speed", "low": 1800, "high": 2200, "unit": "rpm"},
                {"name": "forward_speed", "low": 0.8, "high": 1.2, "unit": "m/s"},
                {"name": "clearance", "low": 8, "high": 12, "unit": "cm"}],
    "design": {"type": "full_factorial", "levels": 2},
    "responses": [{"name": "chopping_rate", "unit": "%"}, {"name": "bonds_broken"}],
    "simulation": {"fidelity": "smoke",
                   "responses": {"chopping_rate": "chopping_rate_pct",
                                 "bonds_broken": "bonds_broken"},
                   "run": {"dumps": "none", "feed": {"stem_density_per_m2": 600}}},
}
SEEDS = [1, 2]
"""The workflow's seeds by default (Options.seeds = 2 gives 1..2; ``--seeds N``: 1..N)."""
MEASURED_SEED_OFFSET = 100
"""The hidden truth's seeds are 101..100+N: the workflow never simulates these."""


def measured_seeds(seeds: Sequence[int]) -> list[int]:
    """The hidden truth's seeds beside the workflow's ``seeds``, as many."""
    return [MEASURED_SEED_OFFSET + s for s in seeds]


@dataclass(frozen=True)
class Setup:
    settings: NDArray[np.float64]
    holdout: int
    signatures: Mapping[str, tuple[float, ...]]  # candidate -> its trial strengths
    calibration_runs: int
    seeds: tuple[int, ...] = tuple(SEEDS)  # the workflow's; the truth's are measured_seeds


SINGLE = Setup(np.array([[1800.0, 1.0, 10.0], [2200.0, 1.0, 10.0]]), 0,
               {"blade_wear": (30.0,)}, 1)
SINGLE_TRUTH = {"blade_wear": 30.0}

MATRIX_SETTINGS = np.array([[1800.0, 0.9, 9.0], [2200.0, 1.1, 11.0], [2000.0, 1.0, 10.0]])
"""Holding out one, the workflow's fixed draw (holdout_seed 0) holds out the third, the
centre, inside the training settings' box."""
HOLDOUT = 1
SCREEN: dict[str, float] = {"blade_wear": 30.0, "air_drag": 0.15, "non_steady_feed": 0.5,
                            "bond_strength": -0.25}
"""Signature strength of each candidate whose smoke effect the screen measures (blade wear
is known to show; it is screened as the check that the screen sees a known effect)."""
KNOWN_UNMEASURABLE = {
    "wet_adhesion": "acts on straw-straw contacts, under one per frame in a smoke run "
                    "(tests/dem/test_device_physics.py)",
    "straw_ground": "acts on straw resting on the field, none within 0.45 s of a smoke run "
                    "(tests/dem/test_device_physics.py)",
    "swinging_flails": "torque and breaks move within a smoke run's scatter even at 400 N "
                       "tip load (tests/dem/test_device_physics.py, docs/device-record.md)",
    "moisture_bonds": "blades impose displacement and a bond breaks at the strain "
                      "strength / stiffness, which +10 points of moisture raise by 5 % with "
                      "the default sensitivities; broadside impacts broke 10 vs 8 bonds "
                      "even at +29.55 points (docs/device-model.md)",
}
EXISTING = ("bond_strength",)
"""The mis-set existing parameter among the candidates whatever the screen says."""
TRUTH_STRENGTH = {"blade_wear": 20.0, "air_drag": 0.1, "non_steady_feed": 0.8,
                  "bond_strength": -0.15}
"""Each hidden effect's strength: not one its signature was simulated at."""
SCREEN_ALPHA = 0.05


class Bounded(DemEffects):
    """The DEM model with the candidates of ``signatures`` only, simulated at those
    strengths (the library's ranges and parameters kept)."""

    def __init__(self, study: Study, work: Path, signatures: Mapping[str, tuple[float, ...]],
                 jobs: int):
        super().__init__(study, work, jobs=jobs)
        self.signatures = dict(signatures)

    def candidates(self) -> list[Candidate]:
        out = []
        for name, strengths in self.signatures.items():
            c = CANDIDATES[name][0]
            out.append(Candidate(c.name, c.kind, c.parameter, c.low, c.high, strengths,
                                 c.description))
        return out


def measured_csv(study: Study, settings: NDArray[np.float64],
                 truth: Mapping[str, NDArray[np.float64]], n_seeds: int) -> str:
    """One row a trial: each setting with each of the ``n_seeds`` hidden seeds' responses."""
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["trial", *(f.name for f in study.factors), *truth])
    n = 0
    for i, row in enumerate(settings):
        for j in range(n_seeds):
            n += 1
            w.writerow([n, *row, *[truth[r][i, j] for r in truth]])
    return buf.getvalue()


def trial(study: Study, sim: Bounded, setup: Setup, truth: Mapping[str, float]
          ) -> dict[str, Any]:
    """Hide ``truth`` in measured runs, investigate, and say what the workflow found."""
    t0 = time.perf_counter()
    hidden = measured_seeds(setup.seeds)
    runs = sim.simulate(setup.settings, truth, hidden)
    doc = investigate(study, measured_from_text(
        measured_csv(study, setup.settings, runs, len(hidden)), study), sim,
                      Options(seeds=len(setup.seeds), holdout=setup.holdout,
                              calibration_runs=setup.calibration_runs, discriminate=False))
    named = doc["effect"]
    row: dict[str, Any] = {
        "truth": dict(truth) or None, "verdict": doc["verdict"], "reason": doc["reason"],
        "effect": named, "ambiguous_between": doc["ambiguous_between"],
        "correct": (named in truth) if truth else doc["verdict"] == "none",
        "calibrated_strength": None, "true_strength": truth.get(named) if named else None,
        "detected": {r: {"p": d["p"], "mean_residual": d["mean_residual"],
                         "mean_residual_se": d["mean_residual_se"]}
                     for r, d in doc["detected"].items()},
        "gap_on": doc["gap_on"], "gap_before": {}, "gap_after": None,
        "shrink": (doc.get("gap_standardised") or {}).get("shrink"),
        "heldout_p": doc.get("heldout_p"), "simulations": doc["simulations"],
        "wall_s": time.perf_counter() - t0, "document": doc,
    }
    if named or doc["calibration"]:
        cal = doc["calibration"][0]
        row["calibrated_strength"] = cal["strength"]
        row["calibrated_effect"] = cal["effect"]
    for r, g in doc["gap_before"].items():
        row["gap_before"][r] = [g["rmse"], g["rmse_se"]]
    if doc["gap_after"]:
        row["gap_after"] = {r: [g["rmse"], g["rmse_se"]] for r, g in doc["gap_after"].items()}
    return row


def screen(sim: Bounded, settings: NDArray[np.float64], strengths: Mapping[str, float],
           seeds: Sequence[int] = tuple(SEEDS)) -> dict[str, Any]:
    """Each candidate's paired change (with it on minus the study's model, same setting
    and seed) in each response at ``settings`` x the workflow's ``seeds``: mean, SE, t,
    p."""
    names = list(strengths)
    runs = sim.simulate_many([(settings, {}, list(seeds))]
                             + [(settings, {n: strengths[n]}, list(seeds)) for n in names])
    base, out = runs[0], {}
    for name, on in zip(names, runs[1:], strict=True):
        per: dict[str, Any] = {}
        for r in sim.responses:
            d = (on[r] - base[r]).ravel()
            se = float(d.std(ddof=1) / np.sqrt(d.size))
            t = float(d.mean() / se) if se > 0 else (0.0 if d.mean() == 0 else np.inf)
            p = float(2 * stats.t.sf(abs(t), d.size - 1)) if np.isfinite(t) else 0.0
            per[r] = {"mean": float(d.mean()), "se": se, "t": t, "p": p,
                      "base_mean": float(base[r].mean())}
        out[name] = {"strength": strengths[name], "responses": per,
                     "measurable": any(v["p"] < SCREEN_ALPHA for v in per.values())}
    return out


def _fmt_gap(g: Mapping[str, Sequence[float]] | None, r: str) -> str:
    return "-" if not g else f"{g[r][0]:.3g} +- {g[r][1]:.2g}"


def print_rows(rows: list[dict[str, Any]], responses: Sequence[str]) -> None:
    print("| truth | verdict | named | calibrated (truth) | "
          + " | ".join(f"{r} gap before -> after" for r in responses) + " | shrink |")
    for row in rows:
        truth = ", ".join(f"{k} {v:g}" for k, v in (row["truth"] or {}).items()) or "none"
        named = row["effect"] or ", ".join(row["ambiguous_between"]) or "-"
        cal = "-" if row["calibrated_strength"] is None else (
            f"{row['calibrated_strength']:.3g}" + (f" ({row['true_strength']:g})"
                                                   if row["true_strength"] is not None
                                                   else ""))
        gaps = " | ".join(f"{_fmt_gap(row['gap_before'], r)} -> "
                          f"{_fmt_gap(row['gap_after'], r)}" for r in responses)
        shrink = "-" if row["shrink"] is None else f"{row['shrink']:.2f}"
        print(f"| {truth} | {row['verdict']} ({row['reason']}) | {named} | {cal} | {gaps} "
              f"| {shrink} |", flush=True)


def run_matrix(study: Study, work: Path, jobs: int, calibration_runs: int,
               out: Path, n_seeds: int = len(SEEDS)) -> dict[str, Any]:
    t0 = time.perf_counter()
    load0 = os.getloadavg()
    training, _ = holdout_groups(len(MATRIX_SETTINGS), HOLDOUT, 0)
    train = MATRIX_SETTINGS[training]
    probe = Bounded(study, work, {n: (s,) for n, s in SCREEN.items()}, jobs)
    # the screen's pool first (the baseline and the signatures at the training settings),
    # so a run cut short by its time budget still has the screen (it is written at once);
    # the screen's runs are the workflow's signatures, so nothing is simulated twice
    seeds = Options(seeds=n_seeds).seed_list()
    found = screen(probe, train, SCREEN, seeds)
    for name, s in found.items():
        cols = ", ".join(f"{r} {v['mean']:+.3g} +- {v['se']:.2g} (p {v['p']:.2g})"
                         for r, v in s["responses"].items())
        print(f"screen {name} {s['strength']:g}: {cols} -> "
              f"{'measurable' if s['measurable'] else 'not measurable'}", flush=True)
    switches = [n for n, s in found.items() if s["measurable"] and n not in EXISTING]
    candidates = {n: (SCREEN[n],) for n in [*switches, *EXISTING]}
    sim = Bounded(study, work, candidates, jobs)
    setup = Setup(MATRIX_SETTINGS, HOLDOUT, candidates, calibration_runs, tuple(seeds))
    # the existing parameter is hidden too when the screen sees it: the workflow must then
    # name it (or call it absorbed), not blame a switch
    hidden = [*switches, *(n for n in EXISTING if found[n]["measurable"])]
    truths: list[dict[str, float]] = [{}, *({n: TRUTH_STRENGTH[n]} for n in hidden)]
    rows: list[dict[str, Any]] = []

    def write() -> dict[str, Any]:
        result = {"mode": "matrix", "settings": MATRIX_SETTINGS.tolist(), "seeds": seeds,
                  "measured_seeds": measured_seeds(seeds), "screen": found,
                  "known_unmeasurable": KNOWN_UNMEASURABLE, "candidates": candidates,
                  "calibration_runs": calibration_runs, "rows": rows,
                  "wall_s": time.perf_counter() - t0, "loadavg_start": load0,
                  "loadavg_end": os.getloadavg(), "runs_in_work": _count_runs(work)}
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(result, indent=1) + "\n")
        return result

    write()
    # every trial's measured runs and the baseline at the held-out setting in one pool, so
    # both LIGGGHTS slots stay busy
    sim.simulate_many([(MATRIX_SETTINGS, {}, seeds),
                       *((MATRIX_SETTINGS, t, measured_seeds(seeds)) for t in truths)])
    result: dict[str, Any] = {}
    for truth in truths:
        rows.append(trial(study, sim, setup, truth))
        print_rows(rows[-1:], sim.responses)
        result = write()
    print()
    print_rows(rows, sim.responses)
    return result


def _count_runs(work: Path) -> int:
    return sum(1 for p in work.glob("*/result.json")) if work.exists() else 0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--matrix", action="store_true",
                    help="the screen and the confusion matrix (default: the one trial)")
    ap.add_argument("--work", type=Path, default=ROOT / "out" / "discrepancy-dem")
    ap.add_argument("--jobs", type=int, default=2, help="LIGGGHTS runs at a time")
    ap.add_argument("--calibration-runs", type=int, default=1,
                    help="step 3's budget of simulations of the training settings")
    ap.add_argument("--seeds", type=int, default=len(SEEDS),
                    help="--matrix: the workflow's seeds per setting (1..N; the hidden "
                         "truth's are 101..100+N)")
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    if args.seeds < 2:
        ap.error("--seeds: at least 2 (the detection needs replicates)")
    study = study_from_mapping(DOC)
    name = "discrepancy_dem_matrix.json" if args.matrix else "discrepancy_dem.json"
    out: Path = args.out or ROOT / "bench" / "results" / name
    if args.matrix:
        run_matrix(study, args.work, args.jobs, args.calibration_runs, out, args.seeds)
        print(f"wrote {out}")
        return
    t0 = time.perf_counter()
    sim = Bounded(study, args.work, SINGLE.signatures, args.jobs)
    row = trial(study, sim, SINGLE, SINGLE_TRUTH)
    wall = time.perf_counter() - t0
    print(f"DEM smoke, {SINGLE_TRUTH} hidden: {row['simulations']} simulated (setting, seed) "
          f"pairs, {wall:.0f} s")
    print_rows([row], sim.responses)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"wall_s": wall, "document": row["document"]}, indent=1) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
