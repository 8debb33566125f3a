"""The Python API the worker calls: one design point, one run directory, one result.

``simulate(spec, run_dir)`` validates, writes the inputs, runs LIGGGHTS through the one
runner, checks that the run stayed physical, post-processes, and writes ``result.json``.
It returns a :class:`RunResult` or raises: InputError for a bad specification (before
anything starts), SimulationError (with the LIGGGHTS log tail) for a run that failed or
went unstable. A failed run keeps its directory, log and a ``result.json`` saying why.
"""

from __future__ import annotations

import json
import math
import re
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from solver.dem.binary import liggghts_binary
from solver.dem.model.plan import RunPlan, plan_run
from solver.dem.model.prepare import PreparedRun, prepare_run
from solver.dem.model.spec import RunSpec
from solver.dem.parallel import decompose
from solver.dem.post.analyse import analyse, prune_dumps
from solver.dem.runner import run_liggghts
from solver.errors import SimulationError
from solver.textfiles import log_tail

SCHEMA = "demdoe.dem-run/1"
RESULT_FILE = "result.json"
UNSTABLE_SPEED_FACTOR = 3.0
"""A straw sphere faster than this many blade-tip speeds has gained energy from nowhere."""
TIMEOUT_FACTOR = 200.0
"""Default wall-time budget: this many seconds per million particle-steps, plus a minute."""
_DT_WARNING = re.compile(r"^WARNING:.*time ?step.*$", re.IGNORECASE | re.MULTILINE)

CLI_KEYS = ("chopping_rate_pct", "throwing_cv_pct", "torque_mean_nm", "torque_peak_nm",
            "power_mean_w", "power_peak_w", "bonds_broken", "straw_mass_in_kg",
            "fragment_lengths_mm")


@dataclass(frozen=True)
class RunResult:
    """A completed run: its responses and where its files are."""

    run_dir: Path
    status: str
    responses: dict[str, Any]
    document: dict[str, Any]

    def headline(self) -> dict[str, Any]:
        """The fields ``demdoe simulate --json`` prints."""
        out = {k: self.responses.get(k) for k in CLI_KEYS}
        out["status"] = self.status
        return out


def _timeout(prep: PreparedRun) -> float:
    return _budget(prep.feed.straw_count, prep.plan)


def _budget(straw_count: float, plan: RunPlan) -> float:
    particle_steps = straw_count * plan.chain.sphere_count * plan.steps
    return 60.0 + TIMEOUT_FACTOR * particle_steps / 1e6


def expected_particle_steps(plan: RunPlan) -> float:
    """Particle-steps of a run, known before it starts (no files written): the feed rate
    times the simulated time bounds the straw that enters."""
    straws = plan.feed_rate_stems_s * plan.simulated_time_s + 1.0
    return straws * plan.chain.sphere_count * plan.steps


def time_budget_s(spec: RunSpec) -> float:
    """The wall-time budget of a run, known before it starts. The service sets its task
    time limits from this."""
    return 60.0 + TIMEOUT_FACTOR * expected_particle_steps(plan_run(spec)) / 1e6


def _instability(prep: PreparedRun, responses: dict[str, Any], log_text: str) -> str | None:
    """Why the run is not to be trusted although LIGGGHTS finished, or None."""
    warning = _DT_WARNING.search(log_text)
    if warning:
        return f"time step warning: {warning.group(0).strip()}"
    tip = prep.plan.omega_rad_s * prep.plan.geometry.blade_tip_radius_m
    vmax = responses.get("max_straw_speed_m_s")
    if vmax is not None and (not math.isfinite(vmax) or vmax > UNSTABLE_SPEED_FACTOR * tip):
        return (f"straw sphere at {vmax:.3g} m/s, over {UNSTABLE_SPEED_FACTOR:g}x the blade "
                f"tip speed {tip:.3g} m/s (unstable integration)")
    for key in ("torque_peak_nm", "power_peak_w", "chopping_rate_pct"):
        value = responses.get(key)
        if isinstance(value, float) and not math.isfinite(value):
            return f"{key} is not finite"
    return None


def _write(run_dir: Path, doc: dict[str, Any]) -> None:
    (run_dir / RESULT_FILE).write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n")


def _tail(log: Path, n: int = 50) -> str:
    return log_tail(log, n)


def simulate(spec: RunSpec, run_dir: Path, *, cancel: threading.Event | None = None,
             binary: Path | None = None, timeout_s: float | None = None) -> RunResult:
    """Run one design point in ``run_dir``; see the module docstring for what it raises."""
    plan = plan_run(spec)  # InputError here, before any file exists
    ranks = decompose(plan)  # so is a rank count the chamber cannot be split into
    launcher = ranks.launcher()  # and an unknown DEMDOE_MPI_YIELD
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / RESULT_FILE).unlink(missing_ok=True)
    t0 = time.monotonic()
    prep = prepare_run(spec, run_dir, plan=plan)
    t_prep = time.monotonic() - t0
    doc: dict[str, Any] = {
        "schema": SCHEMA, "status": "running", "spec": spec.canonical(), "key": spec.key(),
        "physics": {"enabled": spec.physics.enabled(),
                    "differs_from_study": spec.physics.differs_from_study(),
                    "switches": spec.physics.model_dump()},
        "plan": prep.summary(), "geometry": prep.geometry.summary,
        # the launcher as run: whether the ranks yield their CPUs is decided at the start
        "parallel": {**ranks.summary(), "launcher": launcher},
    }
    try:
        exe = binary if binary is not None else liggghts_binary(ranks.flavour)
        outcome = run_liggghts(prep.deck, run_dir, timeout_s=timeout_s or _timeout(prep),
                               binary=exe, cancel=cancel, launcher=launcher)
        responses = analyse(prep)
        reason = _instability(prep, responses, outcome.log_path.read_text(errors="replace"))
        if reason:
            raise SimulationError(f"unstable run: {reason}", field="simulation",
                                  log_tail=_tail(outcome.log_path), retryable=False)
    except SimulationError as err:
        doc.update(status="failed", reason=err.message, retryable=err.retryable,
                   log_tail=err.log_tail)
        _write(run_dir, doc)
        raise
    particle_steps = prep.feed.straw_count * plan.chain.sphere_count * plan.steps
    doc.update(
        status="completed", responses=responses,
        timings={"prepare_s": t_prep, "liggghts_s": outcome.wall_time_s,
                 "post_s": time.monotonic() - t0 - t_prep - outcome.wall_time_s,
                 "particle_steps": particle_steps,
                 "particle_steps_per_s": particle_steps / max(outcome.wall_time_s, 1e-9)},
        dumps_kept=prune_dumps(run_dir, spec.dumps),
    )
    _write(run_dir, doc)
    return RunResult(run_dir=run_dir, status="completed", responses=responses, document=doc)


def load_result(run_dir: Path) -> dict[str, Any] | None:
    """The result.json of a run directory, or None if there is none (or it is unreadable)."""
    try:
        data = json.loads((Path(run_dir) / RESULT_FILE).read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None
    return data if isinstance(data, dict) else None
