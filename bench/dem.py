"""DEM device-model benchmark: does it behave like the machine, and what does it cost?

1. Sweep (``--sweep``): rotor speed 1800/2000/2200 rpm at 1.0 m/s, 10 cm, and forward speed
   0.8/1.2 m/s at 2000 rpm (``--factor C``: clearance 8/10/12 cm at 2000 rpm, 1.0 m/s
   instead; ``--factor A-wide``: rotor speed 1600/2400 rpm, the study's single-factor
   range), for the default straw (the study's, as EDEM ran it: docs/straw-model.md
   section 3) and, with ``--weak F``, also for a straw whose table
   strengths are scaled by F, at ``--fidelity`` (default bench). Prints chopping rate,
   throwing CV (and the CV counting noise alone would give), torque and power mean/peak,
   bonds broken, retained mass, status; then, per response, its least-squares trend with
   rotor speed, with forward speed and with clearance over all replicates (slope, standard
   error, p; and with the seed as a block, since a seed fixes the feed) and whether it
   rises beyond twice its error. ``--seeds N --first-seed F`` runs replicates;
   ``--also FILE`` adds rows of an earlier run of this command to the table and the trends;
   ``--collect DIR`` the finished runs of an earlier sweep's ``--work`` directory.
2. Cost (``--cost``): wall time and particle-steps per second per preset (smoke, bench; the
   study preset is only sized, it is a cluster job), and the cost per active
   particle-step of our deck against the bare bonded-straw deck (the same straws, bonds and
   contacts, released together on a plane: no meshes, no feed loop, no output).

Usage: python -m bench.dem [--sweep [--factor A|B|C|A-wide] [--seeds N] [--first-seed F]
       [--also FILE]] [--collect WORK_DIR] [--cost] [--jobs 2] [--out bench/results/dem.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from solver.dem.model.fidelity import PRESETS  # noqa: E402
from solver.dem.model.plan import plan_run  # noqa: E402
from solver.dem.model.prepare import prepare_run  # noqa: E402
from solver.dem.model.spec import RunSpec, parse_spec  # noqa: E402
from solver.dem.runner import run_liggghts  # noqa: E402
from solver.dem.simulate import simulate  # noqa: E402
from solver.errors import SimulationError  # noqa: E402

POINTS = [(1800, 1.0, 10.0), (2000, 1.0, 10.0), (2200, 1.0, 10.0), (2000, 0.8, 10.0),
          (2000, 1.2, 10.0)]
CLEARANCE_POINTS = [(2000, 1.0, 8.0), (2000, 1.0, 10.0), (2000, 1.0, 12.0)]
"""The study's clearance levels at the centre of A and B (its BBD runs them at 8 / 10 / 12 cm)."""
WIDE_ROTOR_POINTS = [(1600, 1.0, 10.0), (2400, 1.0, 10.0)]
"""The ends of the study's single-factor range of A (1600-2400 rpm, tried before its BBD),
at the centre of B and C. Why: twice the BBD's lever arm halves the error of R1's slope for
the same runs, and R1's scatter between seeds is as large as its rise over 1800-2200."""
CENTRE = {"rotor_speed_rpm": 2000, "forward_speed_m_s": 1.0, "clearance_cm": 10.0}
"""Where the factors not swept in a trend are held."""
KEYS = ("chopping_rate_pct", "chopping_rate_basis", "straws_sampled",
        "chopping_rate_counting_se_pct", "straws_unchopped", "throwing_cv_pct",
        "throwing_basis", "throwing_cv_noise_pct", "thrown_pieces_effective",
        "torque_mean_nm", "torque_peak_nm",
        "power_mean_w", "power_peak_w", "bonds_broken", "bonds_total", "straw_mass_in_kg",
        "retained_final_kg", "straws_entered", "strikes_per_straw", "single_sphere_mass_pct",
        "straw_time_share_pct", "unchopped_place_pct")


def _labels(spec: dict[str, Any]) -> dict[str, Any]:
    """What a row says of its run: the swept fields, and the straw variant (a run with
    parameter overrides is the weakened straw)."""
    return {"spec": {k: spec[k] for k in ("rotor_speed_rpm", "forward_speed_m_s",
                                          "clearance_cm", "seed")},
            "variant": "weakened" if spec.get("params") else "study"}


def _completed(responses: dict[str, Any], wall_s: float,
               timings: dict[str, Any]) -> dict[str, Any]:
    return {**{k: responses.get(k) for k in KEYS}, "status": "completed", "wall_s": wall_s,
            "particle_steps_per_s": timings["particle_steps_per_s"]}


def _one(args: tuple[dict[str, Any], str]) -> dict[str, Any]:
    data, out = args
    spec = parse_spec(data)
    t0 = time.monotonic()
    try:
        r = simulate(spec, Path(out))
        row = _completed(r.responses, time.monotonic() - t0, r.document["timings"])
    except SimulationError as err:
        row = {"status": "failed", "reason": err.message, "wall_s": time.monotonic() - t0}
    return {**row, **_labels(data)}


def collect(work: Path) -> list[dict[str, Any]]:
    """Rows of the runs a sweep finished under ``work`` (one directory per run, each with its
    result.json), e.g. of a sweep that was stopped before it wrote its JSON. Why: a sweep
    writes its table only at the end, and replicates are hours of machine time."""
    rows = []
    for result in sorted(work.glob("*/result.json")):
        doc = json.loads(result.read_text())
        if doc.get("status") != "completed":
            continue
        timings = doc["timings"]
        wall = sum(timings.get(k, 0.0) for k in ("prepare_s", "liggghts_s", "post_s"))
        rows.append({**_completed(doc["responses"], wall, timings), **_labels(doc["spec"])})
    return rows


FACTOR_POINTS = {"A": [p for p in POINTS if p[1] == 1.0],
                 "B": [p for p in POINTS if p[0] == 2000], "C": CLEARANCE_POINTS,
                 "A-wide": WIDE_ROTOR_POINTS, "both": POINTS}


def sweep(fidelity: str, weak: float | None, jobs: int, work: Path, *, seeds: int = 1,
          first_seed: int = 1, dumps: str = "none", factor: str = "both"
          ) -> list[dict[str, Any]]:
    tasks = []
    for variant in ("study", "weakened") if weak is not None else ("study",):
        for seed in range(first_seed, first_seed + seeds):
            for a, b, c in FACTOR_POINTS[factor]:
                data: dict[str, Any] = {"rotor_speed_rpm": a, "forward_speed_m_s": b,
                                        "clearance_cm": c, "fidelity": fidelity,
                                        "dumps": dumps, "seed": seed}
                if variant == "weakened" and weak is not None:
                    data["params"] = {"bond_normal_strength": 7.7e6 * weak,
                                      "bond_tangential_strength": 7.2e6 * weak}
                tasks.append((data, str(work / f"{variant}-{a}-{b}-{c}-s{seed}")))
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(_one, tasks))


TREND_RESPONSES = ("chopping_rate_pct", "torque_mean_nm", "power_mean_w", "bonds_broken",
                   "strikes_per_straw")


def _blocked_slope(pts: list[tuple[float, float, int]]) -> tuple[float, float, float] | None:
    """Slope of y on x with one intercept per seed (a randomised block design), its standard
    error and two-sided p; None without two seeds that each saw two levels. Why: a seed
    fixes the feed (where and when each stem enters), and at the rotor-speed points the
    feed does not depend on the factor, so the same seed is the same straw at every level
    (common random numbers). The seed-to-seed part of the scatter then cancels in the
    comparison, and the slope's error is the within-seed scatter only."""
    import statsmodels.api as sm

    seeds = sorted({s for _, _, s in pts if len({x for x, _, t in pts if t == s}) >= 2})
    use = [p for p in pts if p[2] in seeds]
    if len(seeds) < 2 or len(use) <= len(seeds) + 1:
        return None
    x = np.array([p[0] for p in use])
    dummies = np.array([[float(p[2] == s) for s in seeds] for p in use])
    fit = sm.OLS(np.array([p[1] for p in use]), np.column_stack([x, dummies])).fit()
    return float(fit.params[0]), float(fit.bse[0]), float(fit.pvalues[0])


def trends(rows: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Does a response rise with rotor speed (at B 1.0, C 10), with forward speed (at A
    2000, C 10) and with clearance (at A 2000, B 1.0), beyond the scatter of the
    replicates? Each trend takes the runs where the other two factors sit at the centre
    (:data:`CENTRE`), so no run of one sweep leaks into another's slope. Least-squares
    slope over every completed run (replicates as separate points), its standard error and
    two-sided p (scipy.stats.linregress), and the per-level means; and the same slope with
    the seed as a block (:func:`_blocked_slope`). "rises" is the blocked verdict where
    there is one (slope > 2 standard errors), else the pooled one. ``residual_sd`` is one
    run's scatter about the pooled line; for R1, ``counting_se_rms`` (root mean square of
    the runs' own counting errors) says how much of that scatter is which straws a run
    happened to hold."""
    from scipy import stats

    out: dict[str, dict[str, Any]] = {}
    for factor, key in (("A", "rotor_speed_rpm"), ("B", "forward_speed_m_s"),
                        ("C", "clearance_cm")):
        runs = [r for r in rows if r["status"] == "completed" and r["variant"] == "study"
                and _held(r, key)]
        for name in TREND_RESPONSES:
            pts = [(float(r["spec"][key]), float(r[name]), int(r["spec"]["seed"]))
                   for r in runs if r.get(name) is not None]
            levels = sorted({x for x, _, _ in pts})
            if len(levels) < 2:
                continue
            fit = stats.linregress([x for x, _, _ in pts], [y for _, y, _ in pts])
            entry: dict[str, Any] = {
                "slope": float(fit.slope), "slope_se": float(fit.stderr),
                "p_value": float(fit.pvalue), "runs": len(pts),
                "means": {str(lv): float(np.mean([y for x, y, _ in pts if x == lv]))
                          for lv in levels},
                "rises": bool(fit.slope > 2.0 * fit.stderr)}
            if len(pts) > 2:
                resid = [y - (fit.intercept + fit.slope * x) for x, y, _ in pts]
                entry["residual_sd"] = float(np.sqrt(np.sum(np.square(resid)) / (len(pts) - 2)))
            if name == "chopping_rate_pct":
                se = [float(r["chopping_rate_counting_se_pct"]) for r in runs
                      if r.get("chopping_rate_counting_se_pct") is not None]
                if se:
                    entry["counting_se_rms"] = float(np.sqrt(np.mean(np.square(se))))
            blocked = _blocked_slope(pts)
            if blocked is not None:
                entry.update(slope_blocked=blocked[0], slope_blocked_se=blocked[1],
                             p_value_blocked=blocked[2],
                             rises=bool(blocked[0] > 2.0 * blocked[1]))
            out[f"{name} vs {factor}"] = entry
    through = _r1_through_strikes([r for r in rows if r["status"] == "completed"
                                   and r["variant"] == "study"
                                   and _held(r, "rotor_speed_rpm")])
    if through is not None:
        out["chopping_rate_pct vs strikes_per_straw"] = through
    return out


def _held(row: dict[str, Any], swept: str) -> bool:
    """The run has every factor but ``swept`` at the centre (a row without a clearance is
    an older JSON's, whose sweeps all ran at 10 cm)."""
    spec = {"clearance_cm": 10.0, **row["spec"]}
    return all(float(spec[k]) == v for k, v in CENTRE.items() if k != swept)


def _r1_through_strikes(runs: list[dict[str, Any]]) -> dict[str, Any] | None:
    """Does rotor speed act on R1 only through how often a straw is struck? Least squares of
    R1 on strikes per straw, and on strikes and A together (statsmodels OLS): a strike's
    worth of R1, and what A adds once the strikes are known. None with fewer than 5 runs."""
    import statsmodels.api as sm

    use = [r for r in runs if r.get("chopping_rate_pct") is not None
           and r.get("strikes_per_straw") is not None]
    if len(use) < 5:
        return None
    y = np.array([float(r["chopping_rate_pct"]) for r in use])
    k = np.array([float(r["strikes_per_straw"]) for r in use])
    a = np.array([float(r["spec"]["rotor_speed_rpm"]) for r in use])
    alone = sm.OLS(y, sm.add_constant(k)).fit()
    out: dict[str, Any] = {"runs": len(use), "per_strike": float(alone.params[1]),
                           "per_strike_se": float(alone.bse[1]),
                           "p_value": float(alone.pvalues[1])}
    if len(set(a.tolist())) > 1:
        both = sm.OLS(y, sm.add_constant(np.column_stack([k, a]))).fit()
        out.update(a_given_strikes=float(both.params[2]), a_given_strikes_se=float(both.bse[2]),
                   a_given_strikes_p=float(both.pvalues[2]))
    return out


def _active_particle_steps(spec: RunSpec, run_dir: Path) -> tuple[int, Any]:
    prep = prepare_run(spec, run_dir)
    n = prep.plan.chain.sphere_count
    total, active, last = 0, 0, 0
    for b in prep.feed.batches:
        total += active * (b.step - last)
        active += b.count * n
        last = b.step
    total += active * (prep.plan.steps - last)
    return total, prep


BARE = """units si
soft_particles yes
hard_particles yes
atom_style hybrid granular bond
atom_modify map array
boundary f {y} f
newton off on
communicate single vel yes
read_data straws.data
neighbor {skin} bin
neigh_modify delay 0 exclude molecule all
timestep {dt}
{materials}
pair_style gran model hertz tangential history{coh} rolling_friction cdt
pair_coeff * *
bond_style parallel
{bond}
fix floor all wall/gran model hertz tangential history rolling_friction cdt &
  primitive type 3 zplane {zlo}
fix integr all nve/sphere
fix grav all gravity 9.81 vector 0 0 -1
thermo 1000
run {steps}
"""


def bare_cost(prep: Any, run_dir: Path) -> tuple[float, int]:
    """The same straws, bonds and contact models, all integrated from the start, no meshes."""
    deck = (prep.deck.read_text())
    lines = deck.splitlines()
    materials = "\n".join(ln for ln in lines if ln.startswith("fix m_"))
    bond = next(ln for ln in lines if ln.startswith("bond_coeff"))
    coh = " cohesion sjkr2" if "cohesion sjkr2" in deck else ""
    steps = min(prep.plan.steps, 20000)
    text = BARE.format(y="p" if prep.plan.geometry.ends == "periodic" else "f",
                       skin=prep.plan.fidelity.neighbor_skin_m, dt=prep.plan.time_step_s,
                       materials=materials, coh=coh, bond=bond, zlo=prep.box.lo[2],
                       steps=steps)
    (run_dir / "in.bare").write_text(text)
    out = run_liggghts(run_dir / "in.bare", run_dir, timeout_s=3600, log_name="log.bare")
    atoms = prep.feed.straw_count * prep.plan.chain.sphere_count
    return out.wall_time_s, atoms * steps


def cost(work: Path) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name in ("smoke", "bench"):
        spec = RunSpec(rotor_speed_rpm=2000, forward_speed_m_s=1.0, clearance_cm=10.0,
                       fidelity=name, dumps="none")
        run_dir = work / f"cost-{name}"
        aps, prep = _active_particle_steps(spec, run_dir)
        t0 = time.monotonic()
        outcome = run_liggghts(prep.deck, run_dir, timeout_s=7200, allow_lost_atoms=False)
        del t0
        bare_s, bare_ps = bare_cost(prep, run_dir)
        ours = outcome.wall_time_s / aps
        base = bare_s / bare_ps
        out[name] = {"wall_s": outcome.wall_time_s, "steps": prep.plan.steps,
                     "straws": prep.feed.straw_count,
                     "spheres": prep.feed.straw_count * prep.plan.chain.sphere_count,
                     "active_particle_steps": aps,
                     "particle_steps_per_s": aps / outcome.wall_time_s,
                     "bare_particle_steps_per_s": bare_ps / bare_s,
                     "cost_ratio_vs_bare": ours / base}
    study = plan_run(RunSpec(rotor_speed_rpm=2000, forward_speed_m_s=1.0, clearance_cm=10.0,
                             fidelity="study"))
    straws = PRESETS["study"].straws_at(study.stem_density_per_m2, 1.0)
    out["study"] = {"run": False, "steps": study.steps, "time_step_s": study.time_step_s,
                    "straws": straws, "spheres": straws * study.chain.sphere_count,
                    "note": "sized only: a cluster job"}
    return out


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, dict):
        return "/".join(_fmt(x) for x in v.values())
    return "-" if v is None else str(v)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--sweep", action="store_true")
    ap.add_argument("--cost", action="store_true")
    ap.add_argument("--fidelity", default="bench")
    ap.add_argument("--weak", type=float, default=None,
                    help="also sweep a straw with the table's strengths x WEAK")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--seeds", type=int, default=1,
                    help="replicate runs per point (seeds F..F+N-1; 1 is the default seed)")
    ap.add_argument("--first-seed", type=int, default=1, help="F: the first seed")
    ap.add_argument("--factor", choices=tuple(FACTOR_POINTS), default="both",
                    help="sweep only the rotor-speed (A), the forward-speed (B) or the "
                         "clearance (C: 8 / 10 / 12 cm at 2000 rpm, 1.0 m/s) points; A-wide: "
                         "1600 / 2400 rpm at 1.0 m/s, 10 cm; both: A and B")
    ap.add_argument("--also", type=Path, action="append", default=[],
                    help="a JSON this command wrote earlier: its sweep rows join the table "
                         "and the trends (replicates run at another time)")
    ap.add_argument("--collect", type=Path, action="append", default=[],
                    help="a --work directory of an earlier (possibly stopped) sweep: its "
                         "finished runs join the table and the trends; with --collect alone "
                         "nothing is run")
    ap.add_argument("--dumps", default="none", choices=("none", "final", "keep"),
                    help="dump policy of the sweep's runs (keep: re-analysable)")
    ap.add_argument("--work", type=Path)
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "dem.json")
    args = ap.parse_args()
    work = args.work or Path(tempfile.mkdtemp(prefix="demdoe-bench-"))
    doc: dict[str, Any] = {"fidelity": args.fidelity, "weak_factor": args.weak}
    if args.sweep or args.collect or not args.cost:
        rows = [r for f in args.also for r in json.loads(f.read_text()).get("sweep", [])]
        rows += [r for d in args.collect for r in collect(d)]
        if args.sweep or not args.collect:
            rows += sweep(args.fidelity, args.weak, args.jobs, work, seeds=args.seeds,
                          first_seed=args.first_seed, dumps=args.dumps, factor=args.factor)
        doc["sweep"] = rows
        cols = ["variant", "A", "B", "C", "seed", *KEYS, "status", "wall_s"]
        print("\t".join(cols))
        for r in rows:
            s = r["spec"]
            print("\t".join(_fmt(x) for x in [r["variant"], s["rotor_speed_rpm"],
                                              s["forward_speed_m_s"], s["clearance_cm"],
                                              s["seed"],
                                              *(r.get(k) for k in KEYS), r["status"],
                                              r["wall_s"]]))
            if r["status"] != "completed":
                print(f"  reason: {r.get('reason')}")
        doc["trends"] = trends(rows)
        for name, t in doc["trends"].items():
            print(f"trend {name}: " + json.dumps(t))
    if args.cost:
        doc["cost"] = cost(work)
        for name, c in doc["cost"].items():
            print(name, json.dumps(c))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=2) + "\n")
    print(f"wrote {args.out} (runs in {work})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
