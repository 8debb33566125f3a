"""Benchmark: what each surrogate-choice criterion says on the adaptive loop's own runs.

For each seed the loop of ``bench.adaptive`` is run (the default rule, batches of one, the
same seeds and noise), and after 12..17 of its runs, per response, the criteria of
``solver.adaptive.choice`` are computed on those runs: the one-standard-error rule on
leave-one-out squared errors, the leave-one-out log densities and their stacking weight,
and the lack-of-fit likelihood ratio. The truth tells which surrogate was closer to it
(root mean squared error over 2,000 Sobol' points of the box). A criterion that is right
says "quadratic" on the reference problem (its truth is quadratic) and "GP" on hartmann3.

    .venv/bin/python -m bench.adaptive_choice [--seeds 10] [--problems reference,hartmann3]
                                              [--out bench/results/adaptive_choice.json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats
from threadpoolctl import threadpool_limits

from bench import adaptive as ab
from solver.adaptive import Observation, decide
from solver.adaptive.choice import quadratic_preferred, stacking_weight
from solver.adaptive.gp import GaussianProcess, press_logpdf, press_residuals
from solver.adaptive.lack_of_fit import likelihood_ratio
from solver.adaptive.loop import Cache
from solver.adaptive.quadratic import QuadraticPosterior
from solver.design import build_design
from solver.optimize.starts import space_filling
from solver.rsm.terms import model_matrix, model_terms

ROOT = Path(__file__).resolve().parent.parent


def loop_runs(p: ab.Problem, seed: int) -> list[Observation]:
    """The runs the loop makes for ``seed`` (as ``bench.adaptive.run_adaptive``)."""
    study = ab.adaptive_study(p, seed)
    rng = np.random.default_rng(20_000 + seed)
    x0 = build_design(study).coded
    names = [r.name for r in study.responses]
    obs = [Observation(tuple(x), dict(zip(names, y.tolist(), strict=True)), 0)
           for x, y in zip(x0, ab._observe(p, x0, rng), strict=True)]
    cache: Cache = {}
    b = 0
    while True:
        dec = decide(study, obs, spent=len(obs), free=1, cache=cache)
        if dec.action == "stop":
            return obs
        b += 1
        ys = ab._observe(p, dec.points, rng)
        obs += [Observation(tuple(x), dict(zip(names, y.tolist(), strict=True)), b)
                for x, y in zip(dec.points, ys, strict=True)]


def criteria(p: ab.Problem, seed: int, probe: np.ndarray, truth: np.ndarray
             ) -> list[dict[str, Any]]:
    obs = loop_runs(p, seed)
    x_all = np.array([o.coded for o in obs])
    k = x_all.shape[1]
    terms = tuple(model_terms(k, "quadratic"))
    critical = float(stats.chi2.ppf(0.95, k + 1))
    out = []
    for n in range(ab.GOAL_RUNS, len(obs) + 1):
        x = x_all[:n]
        f = model_matrix(x, terms)
        for j, r in enumerate(p.study.responses):
            y = np.array([o.values[r.name] for o in obs[:n]])
            gp = GaussianProcess.fit(r.name, x, y, seed=seed)
            quad = QuadraticPosterior.fit_to(r.name, x, y, terms)
            lq, lg = press_logpdf(f, y), gp.loo_logpdf(x, y)
            out.append({
                "seed": seed, "n": n, "response": r.name,
                "one_se_quadratic": quadratic_preferred(press_residuals(f, y),
                                                        gp.loo_residuals(x, y)),
                "loo_density_quadratic": float(np.mean(lq)), "loo_density_gp": float(np.mean(lg)),
                "stacking_weight": stacking_weight(lq, lg),
                "lof_ratio": likelihood_ratio(x, f, y, seed=seed), "lof_critical": critical,
                "gp_noise_variance": gp.noise_variance, "quadratic_mse": quad.sigma2,
                "rmse_quadratic": float(np.sqrt(np.mean((quad.predict(probe) - truth[:, j]) ** 2))),
                "rmse_gp": float(np.sqrt(np.mean((gp.predict(probe) - truth[:, j]) ** 2))),
            })
    return out


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    def share(sel: list[dict[str, Any]], key: str) -> str:
        return f"{sum(bool(r[key]) for r in sel)}/{len(sel)}"

    out: dict[str, Any] = {}
    for n in sorted({r["n"] for r in rows}):
        sel = [dict(r, density_gp=r["loo_density_gp"] > r["loo_density_quadratic"],
                    weight0=r["stacking_weight"] == 0.0,
                    lof_gp=r["lof_ratio"] >= r["lof_critical"],
                    quad_closer=r["rmse_quadratic"] < r["rmse_gp"] - 1e-12)
               for r in rows if r["n"] == n]
        out[str(n)] = {"one_se_quadratic": share(sel, "one_se_quadratic"),
                       "density_gp": share(sel, "density_gp"),
                       "stacking_all_gp": share(sel, "weight0"),
                       "lof_gp": share(sel, "lof_gp"),
                       "quadratic_closer": share(sel, "quad_closer")}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--problems", default="reference,hartmann3")
    ap.add_argument("--out", type=Path,
                    default=ROOT / "bench" / "results" / "adaptive_choice.json")
    args = ap.parse_args(argv)
    doc: dict[str, Any] = {"seeds": args.seeds, "problems": {}}
    print(f"{'problem':<11} {'n':>3} {'1-SE: quad':>10} {'LOO dens: GP':>12} "
          f"{'stack: all GP':>13} {'LR: GP':>7} {'quad closer':>11}")
    for name in [s.strip() for s in args.problems.split(",") if s.strip()]:
        p = ab.PROBLEMS[name]()
        probe = space_filling(2000, len(p.study.factors), seed=0, sampler="sobol")
        truth = p.truth(probe)
        with threadpool_limits(limits=1, user_api="blas"):
            rows = [r for seed in range(args.seeds) for r in criteria(p, seed, probe, truth)]
        doc["problems"][name] = {"summary": summary(rows), "rows": rows}
        for n, s in doc["problems"][name]["summary"].items():
            print(f"{name:<11} {n:>3} {s['one_se_quadratic']:>10} {s['density_gp']:>12} "
                  f"{s['stacking_all_gp']:>13} {s['lof_gp']:>7} {s['quadratic_closer']:>11}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
