"""Confusion matrix of the discrepancy workflow on the synthetic backend.

Each trial hides a truth in measured data the workflow is not told about: one declared
effect at a random strength, none, a random pair of switches, or an out-of-library change
(a random polynomial over terms no candidate uses), at random settings, with measurement
noise at 0.5, 1 or 2 times the study's nominal level, on few (5 settings x 2 trials) or many
(14 x 3) points, four settings held out. It prints the table and writes JSON (default
bench/results/discrepancy.json):

    .venv/bin/python -m bench.discrepancy [--per-cell N] [--seed S] [--out FILE]

Effect size is the truth's change in units of the comparison's noise at each point (the SD
of one residual: measurement noise over the trials there and the seed scatter over the
seeds), RMS over the measured settings and responses; the issue's goal counts single
effects larger than twice the noise.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from solver.backends.synthetic import SyntheticBackend
from solver.discrepancy import Options, investigate, measured_from_text
from solver.discrepancy.hidden import random_settings, trials_csv, with_effects
from solver.discrepancy.search import DEFAULT_SEARCH, SEARCHES, Search
from solver.study import Study, load_study

ROOT = Path(__file__).resolve().parent.parent
NOISE = {"chopping_rate": 0.5, "throwing_cv": 0.1}
SCALES = (0.5, 1.0, 2.0)
POINTS = {"few": (5, 2), "many": (14, 3)}
SEEDS = 2
SEED_SD = {"chopping_rate": 0.3, "throwing_cv": 0.06}  # as the study's simulation block
OOL_TERMS = ("ABC", "A^3", "B^3", "C^3", "A^2B", "AB^2", "B^2C", "AC^2")


def _strength(rng: np.random.Generator, low: float, high: float) -> float:
    side = high if low == 0.0 or rng.random() < 0.5 else low
    return float(side * rng.uniform(0.2, 1.0))


def _truths(study: Study, sim: SyntheticBackend, per_cell: int, rng: np.random.Generator
            ) -> list[dict[str, Any]]:
    cands = sim.candidates()
    switches = [c for c in cands if c.kind == "switch"]
    out: list[dict[str, Any]] = []
    for scale in SCALES:
        for points in POINTS:
            def add(case: str, effects: dict[str, float], extra: dict[str, Any] | None = None,
                    scale: float = scale, points: str = points) -> None:
                out.append({"case": case, "effects": effects, "extra": extra or {},
                            "scale": scale, "points": points})

            for _ in range(per_cell):
                for c in cands:
                    add("single", {c.name: _strength(rng, c.low, c.high)})
            for _ in range(max(1, per_cell * 2)):
                add("null", {})
                a, b = rng.choice(len(switches), size=2, replace=False)
                add("pair", {switches[i].name: _strength(rng, switches[i].low,
                                                         switches[i].high) for i in (a, b)})
                terms = rng.choice(len(OOL_TERMS), size=2, replace=False)
                sig = {"chopping_rate": {OOL_TERMS[t]: float(rng.normal(0, 2.0))
                                         for t in terms},
                       "throwing_cv": {OOL_TERMS[terms[0]]: float(rng.normal(0, 0.3))}}
                add("out_of_library", {"unmodelled": 1.0}, {"unmodelled": {"signature": sig}})
    return out


def _effect_size(truth: SyntheticBackend, x: Any, effects: dict[str, float], scale: float,
                 reps: int, seeds: int) -> float:
    """RMS of the truth's change over the comparison's noise at each point, the SD of one
    residual: sqrt(sigma_m^2 / trials + sigma_s^2 / seeds)."""
    if not effects:
        return 0.0
    base, on = truth.mean(x, {}), truth.mean(x, effects)
    sd = {r: float(np.sqrt((scale * NOISE[r]) ** 2 / reps + SEED_SD[r] ** 2 / seeds))
          for r in base}
    z = np.concatenate([(on[r] - base[r]) / sd[r] for r in base])
    return float(np.sqrt(np.mean(z ** 2)))


def run_trial(study: Study, sim: SyntheticBackend, t: dict[str, Any], seed: int,
              calibration: Search = DEFAULT_SEARCH) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    truth = with_effects(study, t["extra"]) if t["extra"] else sim
    n, reps = POINTS[t["points"]]
    x = random_settings(study, n, rng)
    noise = {r: t["scale"] * sd for r, sd in NOISE.items()}
    text = trials_csv(study, truth, x, t["effects"], noise, reps, rng)
    doc = investigate(study, measured_from_text(text, study), sim,
                      Options(seeds=SEEDS, holdout=4 if n >= 10 else 1,
                              calibration=calibration))
    g = doc.get("gap_standardised") or {}
    return {**{k: t[k] for k in ("case", "scale", "points")}, "truth": sorted(t["effects"]),
            "size": _effect_size(truth, x, t["effects"], t["scale"], reps, SEEDS),
            "verdict": doc["verdict"], "reason": doc["reason"], "effect": doc["effect"],
            "tied": doc["ambiguous_between"], "shrink": g.get("shrink"),
            "excess_before": (g.get("before") or {}).get("excess"),
            "excess_after": (g.get("after") or {}).get("excess"),
            "shrink_low": (g.get("shrink_interval") or {}).get("low"),
            "shrink_high": (g.get("shrink_interval") or {}).get("high"),
            "heldout_p": doc.get("heldout_p"),
            "gap_points": sum(len(v["points"]) for v in doc["gap_before"].values()),
            "simulations": doc["simulations"]}


def _outcome(r: dict[str, Any]) -> str:
    if r["verdict"] == "named":
        return str(r["effect"])
    return r["verdict"]


def judged(r: dict[str, Any]) -> str:
    """The gap goal (after <= 50 % of before) judged against the shrink's 95 % interval
    (solver/discrepancy/gap.py shrink_interval): ``shown`` when even its high end is at most
    0.5, ``contradicted`` when even its low end is above 0.5, else ``undecided`` (the
    held-out gap is too uncertain to tell; its high end is unbounded when the gap before is
    not shown to exceed noise there)."""
    if r["shrink_high"] is not None and r["shrink_high"] <= 0.5:
        return "shown"
    if r["shrink_low"] is not None and r["shrink_low"] > 0.5:
        return "contradicted"
    return "undecided"


def _shrinks(sel: list[dict[str, Any]]) -> dict[str, Any]:
    s = [r["shrink"] for r in sel]
    j = Counter(judged(r) for r in sel)
    return {"n": len(s), "median": float(np.median(s)) if s else None,
            "share_at_most_half": sum(1 for x in s if x <= 0.5) / len(s) if s else None,
            **{k: j.get(k, 0) for k in ("shown", "contradicted", "undecided")},
            "undecided_no_gap_before": sum(1 for r in sel if r["shrink_high"] is None),
            "median_shrink_high": float(np.median(hs)) if (hs := [
                r["shrink_high"] for r in sel if r["shrink_high"] is not None]) else None}


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    def rate(sel: list[dict[str, Any]], ok: Any) -> dict[str, Any]:
        k = sum(1 for r in sel if ok(r))
        return {"n": len(sel), "k": k, "rate": k / len(sel) if sel else None}

    singles = [r for r in rows if r["case"] == "single"]
    big = [r for r in singles if r["size"] > 2.0]
    named = [r for r in rows if r["verdict"] == "named" and r["shrink"] is not None
             and r["case"] in ("single", "pair")]
    pairs = [r for r in rows if r["case"] == "pair"]
    return {
        "trials": len(rows),
        "correct_name_effect_over_2x_noise": rate(big, lambda r: r["effect"] == r["truth"][0]),
        "wrong_name_effect_over_2x_noise": rate(
            big, lambda r: r["verdict"] == "named" and r["effect"] != r["truth"][0]),
        "correct_name_effect_under_2x_noise": rate(
            [r for r in singles if r["size"] <= 2.0], lambda r: r["effect"] == r["truth"][0]),
        "wrong_name_effect_under_2x_noise": rate(
            [r for r in singles if r["size"] <= 2.0],
            lambda r: r["verdict"] == "named" and r["effect"] != r["truth"][0]),
        "false_name_null": rate([r for r in rows if r["case"] == "null"],
                                lambda r: r["verdict"] == "named"),
        "false_name_out_of_library": rate([r for r in rows if r["case"] == "out_of_library"],
                                          lambda r: r["verdict"] == "named"),
        "pair_named_exactly": rate(pairs, lambda r: r["verdict"] == "named" and sorted(
            str(r["effect"]).split("+")) == r["truth"]),
        "pair_named_outside_the_pair": rate(pairs, lambda r: r["verdict"] == "named" and not set(
            str(r["effect"]).split("+")) <= set(r["truth"])),
        "gap_shrink_when_named": _shrinks(named),
        "gap_shrink_when_named_gap_over_noise": _shrinks(
            [r for r in named if r["excess_before"] > 1.0]),
        "gap_shrink_when_named_effect_over_2x_noise": _shrinks(
            [r for r in named if r["size"] > 2.0]),
        "gap_shrink_when_named_by_points": {p: _shrinks(
            [r for r in named if r["points"] == p]) for p in POINTS},
        "out_of_library_by_points": {p: rate(
            [r for r in rows if r["case"] == "out_of_library" and r["points"] == p],
            lambda r: r["verdict"] == "named") for p in POINTS},
        "by_noise": {str(s): rate([r for r in big if r["scale"] == s],
                                  lambda r: r["effect"] == r["truth"][0]) for s in SCALES},
        "by_points": {p: rate([r for r in big if r["points"] == p],
                              lambda r: r["effect"] == r["truth"][0]) for p in POINTS},
    }


def confusion(rows: list[dict[str, Any]]) -> dict[str, dict[str, int]]:
    table: dict[str, Counter[str]] = {}
    for r in rows:
        truth = r["truth"][0] if r["case"] == "single" else r["case"]
        table.setdefault(truth, Counter())[_outcome(r) if r["case"] == "single" or
                                           r["verdict"] != "named" else (
            "named(pair)" if r["case"] == "pair" and "+" in str(r["effect"]) else "named")] += 1
    return {k: dict(v) for k, v in table.items()}


def _num(x: float | None) -> str:
    return f"{x:7.3f}" if x is not None else "      -"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-cell", type=int, default=6,
                    help="trials of each single effect per noise level and point count")
    ap.add_argument("--seed", type=int, default=20261221)
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "discrepancy.json")
    ap.add_argument("--calibration", choices=SEARCHES, default=DEFAULT_SEARCH,
                    help="step 3's search (solver/discrepancy/calibrate.py)")
    args = ap.parse_args()
    study = load_study(ROOT / "examples" / "synthetic_chopper_study.yaml")
    sim = SyntheticBackend.from_study(study)
    rng = np.random.default_rng(args.seed)
    truths = _truths(study, sim, args.per_cell, rng)
    t0 = time.perf_counter()
    rows = [run_trial(study, sim, t, args.seed + i, args.calibration)
            for i, t in enumerate(truths)]
    wall = time.perf_counter() - t0
    summary = summarise(rows)
    print(f"discrepancy workflow on the synthetic backend: {len(rows)} trials, {wall:.1f} s")
    print(f"{'measure':40s} {'k/n':>10s} {'rate':>7s}")
    for key, v in summary.items():
        if isinstance(v, dict) and "rate" in v:
            print(f"{key:40s} {v['k']:>4d}/{v['n']:<5d} {_num(v['rate'])}")
    for key in ("gap_shrink_when_named", "gap_shrink_when_named_gap_over_noise",
                "gap_shrink_when_named_effect_over_2x_noise"):
        g = summary[key]
        print(f"{key[:40]:40s} {g['n']:>10d} median {_num(g['median'])}, "
              f"share <= 0.5: {_num(g['share_at_most_half'])}; against the 95 % interval: "
              f"shown {g['shown']}, contradicted {g['contradicted']}, undecided "
              f"{g['undecided']} ({g['undecided_no_gap_before']} with no gap before shown), "
              f"median high end {_num(g['median_shrink_high'])}")
    for k, g in summary["gap_shrink_when_named_by_points"].items():
        print(f"{'gap shrink when named, points ' + k:40s} {g['n']:>10d} median "
              f"{_num(g['median'])}; shown {g['shown']}, contradicted {g['contradicted']}, "
              f"undecided {g['undecided']} ({g['undecided_no_gap_before']} with no gap "
              f"before shown), median high end {_num(g['median_shrink_high'])}")
    for key in ("out_of_library_by_points",):
        for k, v in summary[key].items():
            print(f"{'false name out of library, ' + k:40s} {v['k']:>4d}/{v['n']:<5d} "
                  f"{_num(v['rate'])}")
    for group in ("by_noise", "by_points"):
        for k, v in summary[group].items():
            print(f"{'correct (> 2x noise), ' + group[3:] + ' ' + k:40s} "
                  f"{v['k']:>4d}/{v['n']:<5d} {_num(v['rate'])}")
    print("\nconfusion (truth -> outcome counts):")
    for truth, outcomes in sorted(confusion(rows).items()):
        print(f"  {truth:18s} " + ", ".join(f"{k} {n}" for k, n in sorted(
            outcomes.items(), key=lambda kv: -kv[1])))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({
        "bench": "discrepancy", "backend": "synthetic", "seed": args.seed,
        "per_cell": args.per_cell, "wall_s": wall, "python": platform.python_version(),
        "summary": summary, "confusion": confusion(rows), "trials": rows}, indent=1) + "\n")
    print(f"\nwrote {args.out}")


if __name__ == "__main__":
    main()
