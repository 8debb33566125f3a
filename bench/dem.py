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
import re
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from solver.dem.model.deck import DUMP_FILE  # noqa: E402
from solver.dem.model.fidelity import PRESETS  # noqa: E402
from solver.dem.model.plan import RunPlan, plan_run  # noqa: E402
from solver.dem.model.prepare import prepare_run  # noqa: E402
from solver.dem.model.spec import RunSpec, parse_spec  # noqa: E402
from solver.dem.post.readers import read_dump  # noqa: E402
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
    return _active_particle_steps_of(prep), prep


def _active_particle_steps_of(prep: Any) -> int:
    """Sphere-steps of released straw: what a run integrates (parked straw not counted)."""
    n = prep.plan.chain.sphere_count
    total, active, last = 0, 0, 0
    for b in prep.feed.batches:
        total += active * (b.step - last)
        active += b.count * n
        last = b.step
    return total + active * (prep.plan.steps - last)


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


STUDY_POINT = {"rotor_speed_rpm": 2000.0, "forward_speed_m_s": 1.0, "clearance_cm": 10.0}
TODAY: dict[str, dict[str, Any]] = {
    "smoke": {"feed_insertion": "parked", "neighbor_bin_m": None, "neighbor_skin_m": 0.012,
              "discharged_straw": "kept"},
    "bench": {"feed_insertion": "parked", "neighbor_bin_m": None, "neighbor_skin_m": 0.012,
              "discharged_straw": "kept"},
    "study": {"feed_insertion": "parked", "neighbor_bin_m": 0.005, "neighbor_skin_m": 0.0015,
              "discharged_straw": "kept"},
}
"""Each preset's settings before issue 26 (every stem parked in the first data file)."""
BINS: dict[str, dict[str, Any]] = {
    "smoke": {"neighbor_bin_m": 0.025}, "bench": {"neighbor_bin_m": 0.025},
    "study": {"neighbor_bin_m": 0.010, "neighbor_skin_m": 0.003},
}
"""The bin lever per preset (issue 26: 25-30 mm bins 1.35-1.45x at smoke and bench; 10 mm
bins with a 3 mm skin 1.37x on a study slice)."""
LEVERS = ("today", "staged", "staged+bins", "staged+bins+removal")
"""Today's deck, then each lever on top of the previous one."""
REMOVED = {"discharged_straw": "removed"}
"""The removal lever: landed straw a chain length behind the outlet plane leaves the run."""


def lever_settings(name: str, fidelity: str) -> dict[str, Any]:
    """The preset settings of lever ``name`` at ``fidelity`` ("preset": as it is now)."""
    if name == "preset":
        return {}
    today = TODAY[fidelity]
    staged = {**today, "feed_insertion": "staged"}
    binned = {**staged, **BINS[fidelity]}
    return {"today": today, "staged": staged, "staged+bins": binned,
            "removal": {**today, **REMOVED}, "staged+bins+removal": {**binned, **REMOVED}}[name]


_LOOP_RE = re.compile(r"^Loop time of ([-+\d.eE]+) on (\d+) procs for (\d+) steps with (\d+) "
                      r"atoms", re.MULTILINE)
_TASK_RE = re.compile(r"^(Pair|Bond|Kspce|Neigh|Comm|Outpt|Modfy|Modify|Other)\s+time \(%\) = "
                      r"([-+\d.eE]+)", re.MULTILINE)
_FIX_RE = re.compile(r"^Fix (\S+) (\S+) time \(%\) = ([-+\d.eE]+)", re.MULTILINE)


def with_fidelity(plan: RunPlan, **changes: Any) -> RunPlan:
    """The plan with its preset's settings changed (a lever under test), all else kept."""
    return replace(plan, fidelity=plan.fidelity.model_copy(update=changes))


def truncate_deck(text: str, steps: int) -> tuple[str, int]:
    """The deck cut after its first ``steps`` steps (the rest of the release loop and the
    final dump dropped), every ``run`` printing LIGGGHTS' breakdown and the fixes timed
    (``modify_timing on``). Returns the deck and the steps it runs."""
    out: list[str] = []
    done = 0
    for line in text.splitlines():
        if line.startswith("run "):
            if not done and "modify_timing on" not in out:
                out.append("modify_timing on")
            n = min(int(line.split()[1]), steps - done)
            out.append(f"run {n} pre yes post yes")
            done += n
            if done >= steps:
                break
            continue
        out.append(line)
    return "\n".join(out) + "\n", done


def log_timing(log_text: str) -> dict[str, Any]:
    """Per ``run`` segment (loop seconds, steps, atoms), and seconds per LIGGGHTS task and
    per fix summed over the segments (``Modfy`` is the fixes' total with modify_timing)."""
    segments = [(float(t), int(s), int(a)) for t, _, s, a in _LOOP_RE.findall(log_text)]
    tasks: dict[str, float] = {}
    for name, sec in _TASK_RE.findall(log_text):
        key = "modify" if name.startswith("Mod") else name.lower()
        tasks[key] = tasks.get(key, 0.0) + float(sec)
    fixes: dict[str, float] = {}
    for fid, style, sec in _FIX_RE.findall(log_text):
        key = f"{fid} ({style})"
        fixes[key] = fixes.get(key, 0.0) + float(sec)
    return {"segments": segments, "tasks_s": tasks, "fixes_s": fixes}


def _released_spheres(prep: Any) -> list[tuple[int, int]]:
    """(step, spheres released by then) at each batch."""
    n = prep.plan.chain.sphere_count
    out, total = [], 0
    for b in prep.feed.batches:
        total += b.count * n
        out.append((b.step, total))
    return out


def _predict(rows: dict[str, dict[str, Any]], steps: int) -> float | None:
    """Core-hours of each lever's whole point from the truncated windows (in place).

    Per-step time is modelled as t0 + c N, N the spheres in the run. c, what one sphere in
    the run costs a step, is what today's window (all of the run's straw resident) costs
    beyond the staged window (only the first batches), per sphere: (tau_today -
    tau_staged) / (N_today - N_staged). Each lever's t0 is then its window's per-step time
    less c times its mean N, and the point costs steps t0 + c x its resident particle-steps
    (today: every sphere from step 0; staged: released straw only). c is the cost of straw
    *waiting or falling in the inlet*; straw under the rotor costs more per sphere, in both
    decks alike, so these are floors and the factor is the overhead removed. Returns c."""
    today, staged = rows.get("today"), rows.get("staged")
    c = None
    if today and staged:
        dn = today["window_mean_spheres"] - staged["window_mean_spheres"]
        c = (today["s_per_step"] - staged["s_per_step"]) / dn if dn > 0 else None
    for r in rows.values():
        if r["resident_particle_steps"] is None:
            r["predicted_core_hours"] = None
            continue
        if c is None:
            seconds = steps * r["s_per_step"]
            r["model"] = {"s_per_step": r["s_per_step"]}
        else:
            t0 = r["s_per_step"] - c * r["window_mean_spheres"]
            seconds = steps * t0 + c * r["resident_particle_steps"]
            r["model"] = {"t0_s_per_step": t0, "s_per_sphere_step": c}
        r["predicted_core_hours"] = seconds / 3600.0
    return c


def _resident(prep: Any, lever: dict[str, Any], active_ps: float,
              survival: list[dict[str, list[float]]] | None) -> float | None:
    """Sphere-steps the lever's deck holds over the whole point: every sphere from step 0
    when parked, released straw when staged, and with removal as the bench-measured
    residence curves say (None without them: a truncated window sees no straw leave)."""
    if lever["feed_insertion"] == "parked":
        return float(prep.feed.straw_count * prep.plan.chain.sphere_count * prep.plan.steps)
    if lever.get("discharged_straw") == "removed":
        return resident_with_removal(prep, survival) if survival else None
    return active_ps


def study_cost(work: Path, windows: dict[str, int], reuse: bool = False,
               survival: list[dict[str, list[float]]] | None = None) -> dict[str, Any]:
    """The study preset at full width on one core, each lever's deck run for its first
    ``windows[lever]`` steps, side by side in this one process (one after the other).
    ``reuse``: take a window's log from an earlier run in ``work`` instead of running it.
    ``survival``: residence curves of removal-lever runs (``--levers`` JSON), for the
    removal lever's resident particle-steps (its window alone cannot show them)."""
    spec = parse_spec({**STUDY_POINT, "fidelity": "study", "cores": 1, "dumps": "none"})
    base = plan_run(spec)
    out: dict[str, Any] = {"point": STUDY_POINT, "steps_full": base.steps,
                           "time_step_s": base.time_step_s, "levers": {}}
    feed = None
    for name in LEVERS:
        if name not in windows:
            continue
        lever = lever_settings(name, "study")
        plan = with_fidelity(base, **lever)
        run_dir = work / f"study-cost-{name}"
        t0 = time.monotonic()
        prep = prepare_run(spec, run_dir, plan=plan, feed=feed)
        feed = prep.feed  # the levers change neither the schedule nor the poses
        prepare_s = time.monotonic() - t0
        text, ran = truncate_deck(prep.deck.read_text(), windows[name])
        deck = run_dir / "in.window"
        deck.write_text(text)
        log = run_dir / "log.window"
        if not (reuse and log.is_file()):
            run_liggghts(deck, run_dir, timeout_s=7200, log_name="log.window")
        timing = log_timing(log.read_text(errors="replace"))
        segs = [sg for sg in timing["segments"] if sg[1] > 0]
        loop = sum(t for t, _, _ in segs)
        window_ps = sum(st * a for _, st, a in segs)
        total = prep.feed.straw_count * plan.chain.sphere_count
        active_ps = float(_active_particle_steps_of(prep))
        row = {"lever": lever, "window_steps": ran, "window_simulated_s": ran * plan.time_step_s,
               "spheres_total": total, "prepare_s": prepare_s, "loop_s": loop,
               "s_per_step": loop / max(1, ran), "ms_per_step": 1000.0 * loop / max(1, ran),
               "window_mean_spheres": window_ps / max(1, ran),
               "window_particle_steps": window_ps,
               "particle_steps_per_s": window_ps / loop if loop > 0 else None,
               "active_particle_steps": active_ps,
               "resident_particle_steps": _resident(prep, lever, active_ps, survival),
               "tasks_s": timing["tasks_s"],
               "fixes_s": dict(sorted(timing["fixes_s"].items(), key=lambda kv: -kv[1])[:8]),
               "segments": segs}
        out["levers"][name] = row
        shown = ("window_steps", "ms_per_step", "particle_steps_per_s")
        print(f"study-cost {name}: {json.dumps({k: row[k] for k in shown})}", flush=True)
    out["s_per_sphere_step"] = _predict(out["levers"], base.steps)
    today = out["levers"].get("today")
    if today and today["predicted_core_hours"]:
        for row in out["levers"].values():
            if row["predicted_core_hours"]:
                row["factor_vs_today"] = (today["predicted_core_hours"]
                                          / row["predicted_core_hours"])
    return out


OUTPUT_FIXES = ("tq (ave/time)", "en (ave/time)", "dtcheck (check/timestep/gran)")
"""The deck's output fixes (solver/dem/model/deck.py, ``_output``); dumps are LIGGGHTS'
``Outpt`` section."""


def output_cost(work: Path, fidelity: str, seed: int = 1) -> dict[str, Any]:
    """What a whole run of the preset's deck spends on output: the torque and energy
    averaging, the time-step check and the dumps, against its loop time, from LIGGGHTS'
    own breakdown (``modify_timing on``)."""
    spec = parse_spec({**STUDY_POINT, "fidelity": fidelity, "dumps": "none", "seed": seed})
    plan = plan_run(spec)
    run_dir = work / f"output-cost-{fidelity}"
    prep = prepare_run(spec, run_dir, plan=plan)
    text, ran = truncate_deck(prep.deck.read_text(), plan.steps)
    (run_dir / "in.timed").write_text(text)
    run_liggghts(run_dir / "in.timed", run_dir, timeout_s=7200, log_name="log.timed")
    timing = log_timing((run_dir / "log.timed").read_text(errors="replace"))
    loop = sum(t for t, _, _ in timing["segments"])
    parts = {k: timing["fixes_s"].get(k, 0.0) for k in OUTPUT_FIXES}
    parts["dumps (Outpt)"] = timing["tasks_s"].get("outpt", 0.0)
    return {"fidelity": fidelity, "steps": ran, "loop_s": loop, "output_s": parts,
            "output_share_pct": 100.0 * sum(parts.values()) / loop if loop > 0 else None}


RESPONSE_KEYS = ("chopping_rate_pct", "throwing_cv_pct", "torque_mean_nm", "torque_peak_nm",
                 "power_mean_w", "power_peak_w", "bonds_broken", "straws_entered",
                 "straw_mass_in_kg", "straw_mass_discharged_kg", "fragments",
                 "strikes_per_straw", "residence_time_mean_s", "bonds_cut_by_removal",
                 "bonds_broken_in_removal_region")


def _arrival_s(prep: Any) -> NDArray[np.float64]:
    """When each stem's foremost sphere reaches the front lip, carried by the field from its
    release pose (what the machine's own part of a straw's stay starts from)."""
    lip = float(prep.geometry.summary["front_lip_x_m"])
    first_x = np.array([p[:, 0].min() for p in prep.feed.release_positions])
    wait = np.maximum(first_x - lip, 0.0) / prep.feed.field_speed_m_s
    return np.asarray(prep.feed.release_time_s + wait)


def residence_survival(prep: Any, frames: list[Any], step_s: float) -> dict[str, list[float]]:
    """What share of a straw's spheres is still in the run tau seconds after it reached the
    front lip (:func:`_arrival_s`), averaged over the straws seen at that tau (a life table:
    a straw that arrived late is seen only as far as the run's end). The removal lever's
    residence, to carry to a longer run of the same machine."""
    n = prep.plan.chain.sphere_count
    arrive = _arrival_s(prep)
    straws = arrive.size
    bins = int(np.ceil(prep.plan.simulated_time_s / step_s)) + 1
    share = np.zeros(bins)
    seen = np.zeros(bins)
    for f in frames:
        t = f.step * prep.plan.time_step_s
        count = np.bincount(f.mol, minlength=straws + 1)[1:straws + 1] / n
        tau = t - arrive
        ok = tau >= 0.0
        k = np.floor(tau[ok] / step_s).astype(int)
        np.add.at(share, k, count[ok])
        np.add.at(seen, k, 1.0)
    keep = seen > 0
    return {"tau_s": (np.flatnonzero(keep) * step_s).tolist(),
            "surviving": (share[keep] / seen[keep]).tolist()}


def resident_with_removal(prep: Any, survival: list[dict[str, list[float]]]) -> float:
    """Resident sphere-steps of ``prep``'s point when each straw stays whole until it reaches
    the lip and then as the mean of ``survival`` (curves of :func:`residence_survival`,
    seed by seed) says; beyond the longest tau seen, as at its end (no later removal: an
    upper bound on the cost)."""
    step = min(c["tau_s"][1] - c["tau_s"][0] for c in survival if len(c["tau_s"]) > 1)
    length = max(len(c["tau_s"]) for c in survival)
    grid = np.arange(length) * step
    curves = [np.interp(grid, c["tau_s"], c["surviving"]) for c in survival]
    mean = np.mean(curves, axis=0)
    n = prep.plan.chain.sphere_count
    end = prep.plan.simulated_time_s
    total = 0.0
    for t_s, t_a in zip(prep.feed.release_time_s, _arrival_s(prep), strict=True):
        waited = min(t_a, end) - t_s
        span = max(end - t_a, 0.0)
        k = int(span // step)
        inside = float(mean[:min(k, length)].sum() * step)
        if k > length:
            inside += float(mean[-1]) * (span - length * step)
        total += waited + inside
    return n * total / prep.plan.time_step_s


def _lever_run(args: tuple[str, dict[str, Any], str]) -> dict[str, Any]:
    """One run as simulate() makes it, with the lever's preset settings."""
    name, data, out = args
    from solver.dem.post.analyse import analyse

    base, _, factor = name.partition("@dt")
    spec = parse_spec(data)
    if factor:  # the time-step lever: the chosen step times the factor (refused above critical)
        spec = parse_spec({**data, "time_step_s": float(factor) * plan_run(spec).time_step_s})
    plan = with_fidelity(plan_run(spec), **lever_settings(base, spec.fidelity))
    t0 = time.monotonic()
    row: dict[str, Any] = {"lever": name, "seed": spec.seed}
    try:
        prep = prepare_run(spec, Path(out), plan=plan)
        outcome = run_liggghts(prep.deck, Path(out), timeout_s=7200)
        r = analyse(prep)
        row.update({k: r.get(k) for k in RESPONSE_KEYS}, status="completed",
                   liggghts_s=outcome.wall_time_s)
        frames = read_dump(Path(out) / DUMP_FILE)
        # released straw still in the run (the dumps hold the active group only)
        row["released_in_run_particle_steps"] = float(sum(
            (b.step - a.step) * a.ids.size for a, b in pairwise(frames)))
        if plan.fidelity.discharged_straw == "removed":
            row["residence_survival"] = residence_survival(
                prep, frames, plan.fidelity.dump_interval_s)
    except SimulationError as err:
        row.update(status="failed", reason=err.message)
    row["wall_s"] = time.monotonic() - t0
    # each run's row next to it, so that a comparison stopped early still has its runs
    (Path(out) / "lever_row.json").write_text(json.dumps(row, indent=2) + "\n")
    return row


def lever_responses(work: Path, levers: list[str], fidelity: str, seeds: int,
                    first_seed: int, jobs: int, baseline: str = "today") -> dict[str, Any]:
    """Each lever's deck against ``baseline``'s (today's unless told) on the same seeds (the
    same field), at the sweep's centre point: per response the mean and seed-to-seed SD per
    lever, and the mean of the paired differences (same seed) with its standard error. A
    lever keeps the physics if no response moves beyond twice that error. A lever
    ``NAME@dtF`` is lever NAME with the chosen time step times F."""
    tasks = [(name, {**{k: v for k, v in CENTRE.items()}, "fidelity": fidelity,
                     "dumps": "none", "seed": seed},
              str(work / f"lever-{name}-{fidelity}-s{seed}"))
             for seed in range(first_seed, first_seed + seeds) for name in [baseline, *levers]]
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        rows = list(pool.map(_lever_run, tasks))
    done = [r for r in rows if r["status"] == "completed"]
    summary: dict[str, Any] = {}
    for name in levers:
        for key in RESPONSE_KEYS:
            pairs = [(a[key], b[key]) for a in done for b in done
                     if a["lever"] == baseline and b["lever"] == name
                     and a["seed"] == b["seed"]
                     and a.get(key) is not None and b.get(key) is not None]
            if len(pairs) < 2:
                continue
            x = np.array(pairs, dtype=float)
            d = x[:, 1] - x[:, 0]
            se = float(d.std(ddof=1) / np.sqrt(len(d)))
            summary[f"{name}: {key}"] = {
                "today_mean": float(x[:, 0].mean()), "today_sd": float(x[:, 0].std(ddof=1)),
                "lever_mean": float(x[:, 1].mean()), "lever_sd": float(x[:, 1].std(ddof=1)),
                "paired_diff": float(d.mean()), "paired_diff_se": se, "pairs": len(d),
                "beyond_scatter": bool(abs(d.mean()) > 2.0 * se) if se > 0 else None}
    return {"fidelity": fidelity, "baseline": baseline, "rows": rows, "summary": summary}


def _study_cost_table(doc: dict[str, Any]) -> str:
    rows = ["lever\twindow steps\tms/step\tparticle-steps/s\tpair/bond/neigh/modify/other s"
            "\tresident particle-steps per point\tpredicted core-h per point\tfactor"]
    for name, r in doc["levers"].items():
        t = r["tasks_s"]
        rows.append("\t".join([name, str(r["window_steps"]), _fmt(r["ms_per_step"]),
                               _fmt(r["particle_steps_per_s"]),
                               "/".join(_fmt(t.get(k, 0.0)) for k in ("pair", "bond", "neigh",
                                                                      "modify", "other")),
                               _fmt(r["resident_particle_steps"]),
                               _fmt(r["predicted_core_hours"]),
                               _fmt(r.get("factor_vs_today"))]))
    return "\n".join(rows)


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
    ap.add_argument("--study-cost", action="store_true",
                    help="the study preset at full width, one core: each lever's deck "
                         "(today: parked straw; staged insertion; + 10 mm bins / 3 mm skin) "
                         "for a truncated window, its particle-steps/s, LIGGGHTS' breakdown "
                         "and the predicted core-hours of the whole point")
    ap.add_argument("--window", type=int, action="append", default=[], metavar="STEPS",
                    help="steps of the study-cost window, one per lever in order (default "
                         "3000 for today, 30000 for the others)")
    ap.add_argument("--output-cost", action="store_true",
                    help="a whole run of the --fidelity preset's deck with LIGGGHTS' "
                         "breakdown: the seconds its output fixes and dumps take")
    ap.add_argument("--residence", type=Path, action="append", default=[],
                    help="--study-cost: a JSON of --levers runs with removal (repeatable; e.g. "
                         "staged+bins+removal at bench): their residence curves give the "
                         "removal lever's resident particle-steps for the study point")
    ap.add_argument("--reuse", action="store_true",
                    help="--study-cost: a window whose log is in --work is not run again")
    ap.add_argument("--levers", nargs="*", default=None,
                    help="run today's deck (or --baseline) and these levers' (staged, "
                         "staged+bins, removal, staged+bins+removal, preset; NAME@dtF: NAME "
                         "with the time step x F; default the first two) on --seeds seeds "
                         "at the centre point (--fidelity) and compare the responses seed "
                         "by seed")
    ap.add_argument("--baseline", default="today",
                    help="--levers: the deck the levers are compared with, seed by seed "
                         "(default today's)")
    ap.add_argument("--work", type=Path)
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "dem.json")
    args = ap.parse_args()
    work = args.work or Path(tempfile.mkdtemp(prefix="demdoe-bench-"))
    doc: dict[str, Any] = {"fidelity": args.fidelity, "weak_factor": args.weak}
    lever_mode = args.study_cost or args.levers is not None or args.output_cost
    if args.study_cost:
        defaults = [3000] + [30000] * (len(LEVERS) - 1)
        sizes = args.window + defaults[len(args.window):]
        survival = None
        if args.residence:
            rows = [r for f in args.residence for r in json.loads(f.read_text())["levers"]["rows"]]
            survival = [r["residence_survival"] for r in rows if r.get("residence_survival")]
        doc["study_cost"] = study_cost(work, dict(zip(LEVERS, sizes, strict=True)),
                                       reuse=args.reuse, survival=survival)
        print(_study_cost_table(doc["study_cost"]))
    if args.output_cost:
        doc["output_cost"] = output_cost(work, args.fidelity)
        print("output-cost " + json.dumps(doc["output_cost"]))
    if args.levers is not None:
        doc["levers"] = lever_responses(work, args.levers or ["staged", "staged+bins"],
                                        args.fidelity,
                                        args.seeds, args.first_seed, args.jobs,
                                        baseline=args.baseline)
        for name, t in doc["levers"]["summary"].items():
            print(f"{name}: " + json.dumps(t))
    if not lever_mode and (args.sweep or args.collect or not args.cost):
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
