"""Fitting bond stiffness, bond strengths and surface energy to the user's targets.

Physics makes this cheap; every quantity has one parameter that controls it (nearly)
proportionally, so each target is a one-dimensional root search started from the
proportional update and refined by the secant in log-log space, not a blind search:

* bending EI: EI = kn I_b L, so EI scales with kn. kn and kt (and their random-spread
  ranges) are scaled together: the ratio kt/kn (the straw's "Poisson") stays the study's.
  A small-deflection bending run (span / 100) measures it; one or two runs.
* bending peak: a straw that kinks peaks at its kink, 4 M_k / l with M_k proportional to
  ``straw_kink_factor`` (docs/straw-model.md section 7): that factor. An unkinked straw
  (``straw_kink_factor: 0``) peaks at fracture, 4 M_f / l with M_f = sigma_max I_b / R_B
  where the stress governs (sigma_max), M_f proportional to ``bond_contact_range_factor``
  where loss of contact does (the default straw; :mod:`.strength`). Large deflection bends
  either a little: hence the secant.
* shear peak: 2 tau_max A_b in the double-shear test: tau_max, or the contact range factor
  where loss of contact governs. That factor moves both peaks, so it fits only the bending
  one when both are given; the shear is then measured and reported, not fitted.
* repose angle: grows with the surface energy gamma but not proportionally (friction alone
  already gives an angle) and, in a small heap, not smoothly: bracket, then Illinois false
  position on gamma, keeping the run closest to the target.

Order matters and is fixed: stiffness first (it changes where the straw breaks in bending),
then the bending strength, then the shear strength, then adhesion (independent of bonds).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from solver.dem.calibration.bending import run_bending
from solver.dem.calibration.presets import CalibrationFidelity
from solver.dem.calibration.repose import run_repose
from solver.dem.calibration.shear import run_shear
from solver.dem.calibration.specimen import BENDING_SPAN_M
from solver.dem.calibration.strength import strength_plan
from solver.dem.calibration.targets import Targets
from solver.dem.materials import DemParameters, parameters_from_mapping
from solver.errors import ModelError

GAMMA_MAX = 20.0
"""J/m^2: the bracket for the surface energy stops here (wet straw is ~0.5)."""


@dataclass
class Iteration:
    target: str
    run: int
    parameter: str
    value: float
    measured: float
    goal: float

    @property
    def residual(self) -> float:
        return self.measured - self.goal

    def as_dict(self) -> dict[str, Any]:
        return {"target": self.target, "run": self.run, "parameter": self.parameter,
                "value": self.value, "measured": self.measured, "goal": self.goal,
                "residual": self.residual, "relative_residual": self.residual / self.goal}


@dataclass
class Calibration:
    params: DemParameters
    iterations: list[Iteration] = field(default_factory=list)
    converged: dict[str, bool] = field(default_factory=dict)
    fitted: dict[str, str | None] = field(default_factory=dict)
    """target -> the parameter fitted to it; None: measured and reported, not fitted."""
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {"converged": self.converged, "fitted": self.fitted, "notes": self.notes,
                "runs": len(self.iterations),
                "iterations": [i.as_dict() for i in self.iterations],
                "parameters": changed_parameters(self.params)}


def changed_parameters(params: DemParameters) -> dict[str, float]:
    """The parameters that differ from the study's: what a ``--params`` file must say."""
    return dict(params.model_dump(exclude_defaults=True))


def _with(params: DemParameters, **values: float) -> DemParameters:
    return parameters_from_mapping({**params.model_dump(), **values})


def _scaled_stiffness(params: DemParameters, factor: float) -> DemParameters:
    return _with(params,
                 bond_normal_stiffness_per_area=params.bond_normal_stiffness_per_area * factor,
                 bond_tangential_stiffness_per_area=(
                     params.bond_tangential_stiffness_per_area * factor),
                 bond_normal_range=params.bond_normal_range * factor,
                 bond_shear_range=params.bond_shear_range * factor)


def _proportional(name: str, parameter: str, base: DemParameters, goal: float,
                  setter: Callable[[DemParameters, float], DemParameters],
                  measure: Callable[[DemParameters, int], float], current: float,
                  tol: float, max_runs: int, out: Calibration) -> DemParameters:
    """Root of measure(x) = goal for a quantity ~ proportional to x: the first update is the
    ratio, then secant steps on log(measured) vs log(x)."""
    x = current
    points: list[tuple[float, float]] = []
    params = base
    for run in range(1, max_runs + 1):
        params = setter(base, x)
        measured = measure(params, run)
        out.iterations.append(Iteration(name, run, parameter, x, measured, goal))
        if abs(measured / goal - 1.0) <= tol:
            out.converged[name] = True
            return params
        if not (measured > 0.0 and math.isfinite(measured)):
            raise ModelError(f"the {name} test measured {measured!r}", field=name)
        points.append((math.log(x), math.log(measured)))
        if len(points) >= 2 and points[-1][1] != points[-2][1]:
            (a0, b0), (a1, b1) = points[-2], points[-1]
            slope = (b1 - b0) / (a1 - a0)
            slope = min(max(slope, 0.25), 4.0)  # keep the step sane when noise dominates
        else:
            slope = 1.0
        x = math.exp(points[-1][0] + (math.log(goal) - points[-1][1]) / slope)
    out.converged[name] = False
    return params


def calibrate(base: DemParameters, targets: Targets, fid: CalibrationFidelity, work: Path,
              *, time_step: float | None = None,
              log: Callable[[str], None] = lambda _m: None) -> Calibration:
    """Fit the targets given, in the fixed order; each run keeps its own directory."""
    result = Calibration(params=base)
    params = base
    tol, max_runs = targets.relative_tolerance, targets.max_runs_per_target

    ei_goal = targets.ei(BENDING_SPAN_M)
    if ei_goal is not None:
        def ei_run(p: DemParameters, run: int) -> float:
            r = run_bending(p, fid, work / f"ei_{run}", time_step=time_step,
                            max_deflection=3.0 * BENDING_SPAN_M / 100.0)
            log(f"bending EI run {run}: {r.figures['ei_simulated_n_m2']:.4g} N m^2")
            return float(r.figures["ei_simulated_n_m2"])
        stiff_base = params
        result.fitted["bending_ei_n_m2"] = "stiffness_factor"
        params = _proportional("bending_ei_n_m2", "stiffness_factor", stiff_base, ei_goal,
                               _scaled_stiffness, ei_run, 1.0, tol, max_runs, result)

    plan = strength_plan(params, targets.bending_peak_load_n is not None,
                         targets.shear_peak_load_n is not None)
    result.notes.extend(plan.notes)
    for note in plan.notes:
        log(note)
    if plan.bending is not None:
        def peak_run(p: DemParameters, run: int) -> float:
            r = run_bending(p, fid, work / f"peak_{run}", time_step=time_step)
            log(f"bending peak run {run}: {r.figures['peak_load_n']:.4g} N, "
                f"fractured {r.figures['fractured']}")
            if not r.figures["fractured"] and r.figures["peak_load_n"] < goal_peak:
                raise ModelError(
                    f"the straw slides off the supports at {r.figures['peak_load_n']:.3g} N "
                    f"without breaking, below the target {goal_peak:g} N",
                    field="bending_peak_load_n",
                    hint="a stiffer straw (bending EI target) breaks before it slides off")
            return float(r.figures["peak_load_n"])
        goal_peak = targets.bending_peak_load_n
        assert goal_peak is not None
        strength_base, knob = params, plan.bending
        result.fitted["bending_peak_load_n"] = knob
        params = _proportional(
            "bending_peak_load_n", knob, strength_base, goal_peak,
            lambda p, x: _with(p, **{knob: x}), peak_run,
            getattr(params, knob), tol, max_runs, result)

    shear_goal = targets.shear_peak_load_n
    if shear_goal is not None:
        def shear_run(p: DemParameters, run: int) -> float:
            r = run_shear(p, fid, work / f"shear_{run}", time_step=time_step)
            log(f"shear run {run}: {r.figures['peak_load_n']:.4g} N "
                f"({r.figures['failure_mode']})")
            return float(r.figures["peak_load_n"])
        shear_knob = plan.shear
        result.fitted["shear_peak_load_n"] = shear_knob
        if shear_knob is None:  # its only knob was fitted to the bending peak: report it
            measured = shear_run(params, 1)
            result.iterations.append(Iteration(
                "shear_peak_load_n", 1, f"{plan.bending} (not fitted)",
                getattr(params, str(plan.bending)), measured, shear_goal))
            result.converged["shear_peak_load_n"] = abs(measured / shear_goal - 1.0) <= tol
        else:
            params = _proportional(
                "shear_peak_load_n", shear_knob, params, shear_goal,
                lambda p, x: _with(p, **{shear_knob: x}),
                shear_run, getattr(params, shear_knob), tol, max_runs, result)

    if targets.repose_angle_deg is not None:
        params = _fit_gamma(params, targets, fid, work, time_step, log, result)
    result.params = params
    return result


def _fit_gamma(params: DemParameters, targets: Targets, fid: CalibrationFidelity, work: Path,
               time_step: float | None, log: Callable[[str], None],
               out: Calibration) -> DemParameters:
    """Bracket the target angle in gamma (doubling), then regula falsi."""
    goal, tol = targets.repose_angle_deg, targets.angle_tolerance_deg
    assert goal is not None
    name = "repose_angle_deg"
    run = 0

    def angle(gamma: float) -> float:
        nonlocal run
        run += 1
        r = run_repose(params, fid, work / f"repose_{run}", surface_energy=gamma,
                       time_step=time_step)
        a = float(r.figures["angle_deg"])
        out.iterations.append(Iteration(name, run, "jkr_surface_energy_straw_straw", gamma,
                                        a, goal))
        log(f"repose run {run}: gamma {gamma:.4g} J/m^2 -> {a:.3g} deg")
        return a

    g_lo, a_lo = 0.0, angle(0.0)
    if a_lo >= goal - tol:
        out.converged[name] = abs(a_lo - goal) <= tol
        if not out.converged[name]:
            raise ModelError(f"without adhesion the heap already stands at {a_lo:.3g} deg, "
                             f"above the target {goal:g}", field=name,
                             hint="friction (static_friction_straw_straw) sets this angle")
        return _with(params, jkr_surface_energy_straw_straw=0.0)
    g_hi = max(params.jkr_surface_energy_straw_straw, 0.05)
    a_hi = angle(g_hi)
    while a_hi < goal - tol and g_hi < GAMMA_MAX and run < targets.max_runs_per_target:
        g_lo, a_lo, g_hi = g_hi, a_hi, 2.0 * g_hi
        a_hi = angle(g_hi)
    tried = [(g_lo, a_lo), (g_hi, a_hi)]
    # Illinois false position: when the same end is kept twice its residual is halved, so
    # the bracket closes from both sides (plain regula falsi creeps along one side of a
    # curve that saturates, as the angle does once the heap stands as a cliff)
    f_lo, f_hi, kept = a_lo - goal, a_hi - goal, ""
    while (min(abs(a - goal) for _, a in tried) > tol and run < targets.max_runs_per_target
           and f_hi > f_lo):
        g = g_lo - f_lo * (g_hi - g_lo) / (f_hi - f_lo)
        a = angle(g)
        tried.append((g, a))
        if a < goal:
            g_lo, f_lo = g, a - goal
            f_hi = f_hi / 2.0 if kept == "hi" else f_hi
            kept = "hi"
        else:
            g_hi, f_hi = g, a - goal
            f_lo = f_lo / 2.0 if kept == "lo" else f_lo
            kept = "lo"
    # the angle of a small heap is noisy in gamma: keep the best run, not the last
    best_g, best_a = min(tried, key=lambda t: abs(t[1] - goal))
    out.converged[name] = abs(best_a - goal) <= tol
    return _with(params, jkr_surface_energy_straw_straw=best_g)


def write_parameters(path: Path, cal: Calibration, fidelity: str) -> Path:
    """A parameter file ``--params`` reads: changed parameters only, provenance as comments."""
    lines = [f"# demdoe calibrate (fidelity {fidelity}): {len(cal.iterations)} runs"]
    for it in cal.iterations:
        lines.append(f"#   {it.target} run {it.run}: {it.parameter} = {it.value:.6g} -> "
                     f"{it.measured:.6g} (goal {it.goal:.6g}, residual {it.residual:+.3g})")
    lines.append("# converged: " + ", ".join(f"{k} {v}" for k, v in cal.converged.items()))
    lines.extend(f"# note: {note}" for note in cal.notes)
    body = yaml.safe_dump(changed_parameters(cal.params), sort_keys=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n" + body, encoding="utf-8")
    return path
