"""The real case, step 1 (detect): this project's own disagreements, with the workflow's
statistics, on data we have.

1. The study's five field trials (examples/reference_field_validation.csv) against the
   study's published simulation surface (the quadratic fitted to its 17 BBD runs).
2. The published surface against our DEM model's stored bench runs: along forward speed
   (A 2000 rpm, C 10 cm; the updraft r = 0.05; seeds 13-16;
   docs/data/rotor_inflow_forward_speed.json) and along rotor speed (B 1.0 m/s, C 10 cm; the
   study's model with the knives; seeds 13-18; docs/data/knives_rotor_speed_seeds13-18.json).
   The "measured" value at a setting is the published surface's mean prediction, its noise
   the surface's standard error there; the simulation is our runs over their seeds.

Naming (step 2) needs the candidates' signatures at bench fidelity, eight candidates x two
strengths x settings x seeds of ~270 s runs, and is not run here. Prints a table and writes
JSON (default bench/results/discrepancy_real.json):

    .venv/bin/python -m bench.discrepancy_real [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from solver import pipeline
from solver.data import read_results
from solver.design.coding import to_coded
from solver.discrepancy.detect import detect
from solver.discrepancy.gap import gap
from solver.discrepancy.measured import Measured, read_measured
from solver.discrepancy.noise import Noise, measurement_noise, seed_scatter
from solver.discrepancy.residuals import response_residuals
from solver.discrepancy.surface import detect_against_results
from solver.study import Study, load_study

ROOT = Path(__file__).resolve().parent.parent
SWEEPS = {"forward_speed": ("rotor_inflow_forward_speed.json", "forward_speed_m_s"),
          "rotor_speed": ("knives_rotor_speed_seeds13-18.json", "rotor_speed_rpm")}
SPEC = {"rotor_speed": "rotor_speed_rpm", "forward_speed": "forward_speed_m_s",
        "clearance": "clearance_cm"}


def field_trials(study: Study) -> dict[str, Any]:
    measured = read_measured(ROOT / "examples" / "reference_field_validation.csv", study)
    table = read_results(ROOT / "examples" / "reference_bbd_results.csv", study)
    detected = detect_against_results(study, measured, table, measurement_noise(measured, None))
    return {"setting": measured.setting(0), "trials": int(measured.counts("chopping_rate")[0]),
            "measured_mean": {r: float(measured.means(r)[0]) for r in measured.responses()},
            "detected": detected}


def published_vs_ours(study: Study, factor: str) -> dict[str, Any]:
    name, column = SWEEPS[factor]
    rows = [r for r in json.loads((ROOT / "docs" / "data" / name).read_text())["sweep"]
            if r.get("status") == "completed"]
    levels = sorted({float(r["spec"][column]) for r in rows})
    settings = np.array([[float(next(r for r in rows if r["spec"][column] == lv)["spec"][
        SPEC[f.name]]) for f in study.factors] for lv in levels])
    analysis = pipeline.analyze(study, read_results(
        ROOT / "examples" / "reference_bbd_results.csv", study))
    model = {m.name: m for m in analysis.models()}["chopping_rate"]
    coded = to_coded(settings, study.factors)
    pred, se = model.predict(coded), model.standard_error(coded)
    measured = Measured(tuple(f.name for f in study.factors), settings,
                        {"chopping_rate": [np.array([p]) for p in pred]},
                        [["published surface"] for _ in levels])
    seeds = [[float(r["chopping_rate_pct"]) for r in rows if float(r["spec"][column]) == lv]
             for lv in levels]
    n = min(len(s) for s in seeds)
    runs = {"chopping_rate": np.array([s[:n] for s in seeds])}
    noise = {"chopping_rate": Noise(float(np.sqrt(np.mean(se ** 2))),
                                    float(model.fit.ls.df_resid), "surface")}
    res = response_residuals(measured, runs, noise,
                             {"chopping_rate": seed_scatter(runs["chopping_rate"])})
    g = gap(measured, res)["chopping_rate"]
    pts = g["points"]
    f = next(x for x in study.factors if x.name == factor)
    step = float(settings[-1, [x.name for x in study.factors].index(factor)]
                 - settings[0, [x.name for x in study.factors].index(factor)])
    return {"factor": factor, "unit": f.unit, "data": name, "seeds": n, "levels": levels,
            "published": [float(p) for p in pred], "published_se": [float(s) for s in se],
            "ours": [float(np.mean(s[:n])) for s in seeds], "points": pts,
            "detected": detect(study, measured, res)["chopping_rate"],
            "published_slope": float((pred[-1] - pred[0]) / step),
            "our_slope": float((np.mean(seeds[-1][:n]) - np.mean(seeds[0][:n])) / step),
            "residual_slope": (pts[-1]["residual"] - pts[0]["residual"]) / step,
            "residual_slope_se": math.hypot(pts[-1]["se"], pts[0]["se"]) / abs(step)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path,
                    default=ROOT / "bench" / "results" / "discrepancy_real.json")
    args = ap.parse_args()
    study = load_study(ROOT / "examples" / "reference_study.yaml")
    field = field_trials(study)
    d = field["detected"]["chopping_rate"]
    print("1. field trials vs the study's published surface, R1 at "
          f"{field['setting']} ({field['trials']} trials)")
    print(f"   measured {field['measured_mean']['chopping_rate']:.2f} %, residual "
          f"{d['mean_residual']:+.2f} +- {d['mean_residual_se']:.2f}, p {d['p']:.3g} "
          f"(noise {d['noise_sd']:.2f}, surface SE {d['seed_sd']:.2f})")
    d2 = field["detected"]["throwing_cv"]
    print(f"   R2: residual {d2['mean_residual']:+.3f} +- {d2['mean_residual_se']:.3f}, "
          f"p {d2['p']:.3g}")
    out: dict[str, Any] = {"field_trials": field, "published_vs_ours": {}}
    for factor in SWEEPS:
        r = published_vs_ours(study, factor)
        out["published_vs_ours"][factor] = r
        print(f"2. published surface vs our bench runs along {factor} ({r['data']}, "
              f"{r['seeds']} seeds)")
        for lv, p, o, pt in zip(r["levels"], r["published"], r["ours"], r["points"],
                                strict=True):
            print(f"   {factor} {lv:g}: published {p:.2f}, ours {o:.2f}, residual "
                  f"{pt['residual']:+.2f} +- {pt['se']:.2f}")
        print(f"   slopes per {r['unit']}: published {r['published_slope']:+.4g}, ours "
              f"{r['our_slope']:+.4g}; residual {r['residual_slope']:+.4g} +- "
              f"{r['residual_slope_se']:.2g}; misfit p {r['detected']['p']:.3g}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
