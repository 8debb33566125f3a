"""The discrepancy workflow end to end: detect, name, add, re-run, show the gap shrink.

Backend-agnostic: it asks an :class:`EffectSimulator` for responses at settings with
effects set, and never knows whether a DEM run or the synthetic model answers. Held-out
settings take part in detection (the question is whether the model agrees at all) and in
the final gap, never in naming or calibration, so the gap after is an honest
out-of-sample figure.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from solver.discrepancy.calibrate import calibrate_strength, calibrate_strength_batched
from solver.discrepancy.detect import detect, significant
from solver.discrepancy.discriminate import discriminating_experiment
from solver.discrepancy.gap import gap, rmse_ratio, shrink_interval, standardised
from solver.discrepancy.measured import Measured
from solver.discrepancy.name import Naming, Score, decide, score
from solver.discrepancy.noise import Noise, measurement_noise, seed_scatter
from solver.discrepancy.residuals import response_residuals, stack, stack_runs
from solver.discrepancy.search import DEFAULT_SEARCH, Search
from solver.discrepancy.signature import Signature
from solver.discrepancy.significance import misfit_p
from solver.discrepancy.simulator import (
    Candidate,
    EffectSimulator,
    Request,
    Runs,
    choose_candidates,
    simulate_many,
)
from solver.errors import InputError
from solver.study.schema import Study

SCHEMA = "demdoe.discrepancy/1"
HELDOUT_ALPHA = 0.01
"""A named effect whose held-out residual is significant at this level is withdrawn."""
MIN_TRAINING_RESIDUALS = 2
"""One strength is fitted, so naming needs one residual more than that."""


@dataclass(frozen=True)
class Options:
    effects: Sequence[str] | None = None  # None: every candidate the simulator has
    seeds: int = 2
    holdout: int | None = None  # None: a third of the settings when there are six or more
    noise: Mapping[str, float] | None = None  # stated measurement SD per response
    holdout_seed: int = 0
    calibration_runs: int = 8
    calibration: Search = DEFAULT_SEARCH  # step 3's search (search.Search)
    # False: an ambiguous verdict names the tied candidates but does not simulate the
    # discriminating experiment's grid (3^k settings x seeds x each tied explanation: over a
    # hundred DEM runs for three factors), for a bench bounded in runs; it stays null
    discriminate: bool = True

    def seed_list(self) -> list[int]:
        """The seeds the workflow simulates each setting at: 1..``seeds``."""
        return list(range(1, self.seeds + 1))


def holdout_groups(n_settings: int, k: int | None, seed: int) -> tuple[list[int], list[int]]:
    """(training, held-out) setting indices; the held-out ones drawn with ``seed``."""
    if k is None:
        k = n_settings // 3 if n_settings >= 6 else 0
    if k < 0:
        raise InputError("must not be negative", field="holdout")
    if n_settings - k < 1 or (k and n_settings - k < 2):
        raise InputError(
            f"{n_settings} distinct measured setting(s) cannot spare {k} for holding out: "
            "naming and calibrating need at least 2 others", field="holdout",
            hint="fewer held out, or more measured settings")
    order = np.random.default_rng(seed).permutation(n_settings)
    held = sorted(int(i) for i in order[:k])
    return [i for i in range(n_settings) if i not in held], held


def check_responses(measured: Measured, sim: EffectSimulator) -> None:
    unknown = [r for r in measured.responses() if r not in sim.responses]
    if unknown:
        raise InputError(f"the simulation has no response {unknown[0]!r}",
                         field=f"measured.{unknown[0]}")


@dataclass(frozen=True)
class Plan:
    """The inputs checked and split: everything that can be refused before any run."""

    candidates: list[Candidate]
    noise: dict[str, Noise]
    train: list[int]
    held: list[int]
    seeds: list[int]


MAX_SEEDS = 50


def plan(measured: Measured, sim: EffectSimulator, options: Options = Options()) -> Plan:
    """Check the request against the measured data and the simulator (InputError naming
    the field), so a service can refuse it before queueing anything."""
    if not 1 <= options.seeds <= MAX_SEEDS:
        raise InputError(f"must be 1..{MAX_SEEDS}", field="seeds")
    check_responses(measured, sim)
    candidates = choose_candidates(sim.candidates(), options.effects)
    noise = measurement_noise(measured, options.noise)
    train, held = holdout_groups(measured.n_settings, options.holdout, options.holdout_seed)
    train_data = measured.subset(train)
    n_train = sum(int((train_data.counts(r) > 0).sum()) for r in measured.responses())
    if n_train < MIN_TRAINING_RESIDUALS:
        raise InputError(
            f"{n_train} measured value(s) to compare after holding out: the comparison "
            f"needs at least {MIN_TRAINING_RESIDUALS}", field="measured",
            hint="more measured settings, or fewer held out")
    return Plan(candidates, noise, train, held, options.seed_list())


def investigate(study: Study, measured: Measured, sim: EffectSimulator,
                options: Options = Options()) -> dict[str, Any]:
    """Run the five steps; returns the ``demdoe.discrepancy/1`` document."""
    p = plan(measured, sim, options)
    candidates, noise, train, held, seeds = p.candidates, p.noise, p.train, p.held, p.seeds
    train_data = measured.subset(train)
    counter = _Counter(sim)

    base = counter.simulate(measured.settings, {}, seeds)
    scatter = {r: seed_scatter(base[r]) for r in measured.responses()}
    all_res = response_residuals(measured, base, noise, scatter)
    detected = detect(study, measured, all_res)
    is_significant = significant(detected)

    base_train = _rows(base, train)
    res_train = response_residuals(train_data, base_train, noise, scatter)
    e, var, df = stack(res_train)
    naming: Naming
    if is_significant:
        sigs = {}
        b0 = stack_runs(res_train, base_train)
        trials = [(c, s) for c in candidates for s in c.trial_strengths]
        sims = iter(counter.simulate_many([(train_data.settings, {c.name: s}, seeds)
                                           for c, s in trials]))
        for c in candidates:
            deltas = [stack_runs(res_train, next(sims)) - b0 for _ in c.trial_strengths]
            sigs[c.name] = Signature.from_runs(list(c.trial_strengths), deltas)
        naming = decide(True, score(candidates, sigs, e, var, df), sigs, e, var, df)
    else:
        naming = decide(False, [], {}, e, var, df)

    doc: dict[str, Any] = {
        "schema": SCHEMA, "study": study.name, "detected": detected,
        "significant": is_significant, "verdict": naming.verdict, "reason": naming.reason,
        "effect": naming.effect, "candidates": naming.candidates_doc(),
        "ambiguous_between": naming.tied if naming.verdict == "ambiguous" else [],
        "calibrated": {}, "calibration": None,
        "noise": {r: n.as_dict() for r, n in noise.items()},
        "seed_scatter": {r: n.as_dict() for r, n in scatter.items()},
        "seeds": len(seeds),
        "training": [measured.setting(g) for g in train],
        "heldout": [measured.setting(g) for g in held],
        "gap_on": "heldout" if held else "training",
        "discriminating_experiment": None, "unexplained": None,
    }
    gap_groups = held or train
    gap_data = measured.subset(gap_groups)
    doc["gap_before"] = gap(gap_data, response_residuals(gap_data, _rows(base, gap_groups),
                                                         noise, scatter))
    doc["gap_after"] = None
    if naming.verdict == "ambiguous" and options.discriminate:
        tied = {s.name: _effects(s) for s in naming.scores if s.name in naming.tied}
        doc["discriminating_experiment"] = discriminating_experiment(
            study, counter, tied, noise, seeds)
    best = naming.best()
    if naming.verdict == "none" and best is not None and naming.reason != "no_disagreement":
        doc["unexplained"] = {"best_candidate": best.name,
                              "chi2_after_best": best.chi2, "p_fit": best.p_fit,
                              "rms_standardised": float(np.sqrt(best.chi2 / e.size))}
    if naming.verdict == "named" and best is not None:
        effects = _effects(best)

        def chi2(runs: Runs) -> float:
            ee, vv, _ = stack(response_residuals(train_data, runs, noise, scatter))
            return float(np.sum(ee ** 2 / vv))

        cals = []
        for c in best.members:  # one pass per member, the others held at their values
            def member_misfit(s: float, name: str = c.name) -> float:
                return chi2(counter.simulate(train_data.settings, {**effects, name: s},
                                             seeds))

            def member_misfits(strengths: list[float], name: str = c.name) -> list[float]:
                return [chi2(r) for r in counter.simulate_many(
                    [(train_data.settings, {**effects, name: s}, seeds) for s in strengths])]

            if options.calibration == "brent":
                cal = calibrate_strength(c, effects[c.name], member_misfit,
                                         max_evals=options.calibration_runs)
            else:
                cal = calibrate_strength_batched(c, effects[c.name], member_misfits,
                                                 max_evals=options.calibration_runs)
            effects[c.name] = cal.strength
            cals.append(cal)
        doc["calibrated"] = {c.parameter: effects[c.name] for c in best.members}
        doc["calibration"] = [cal.as_dict() for cal in cals]
        after = counter.simulate(measured.settings, effects, seeds)
        res_after = response_residuals(gap_data, _rows(after, gap_groups), noise, scatter)
        doc["gap_after"] = gap(gap_data, res_after)
        if held:
            # the held-out check: the named effect, calibrated without these settings, must
            # leave only noise there too; else it fitted the training data by accident
            ee, vv, dfh = stack(res_after)
            p_held = misfit_p(float(np.sum(ee ** 2 / vv)), ee.size, dfh)
            doc["heldout_p"] = p_held
            if p_held < HELDOUT_ALPHA:
                doc.update(verdict="none", reason="fails_heldout", effect=None)
        doc["gap_ratio"] = rmse_ratio(doc["gap_before"], doc["gap_after"])
        before, after_z = standardised(doc["gap_before"]), standardised(doc["gap_after"])
        doc["gap_standardised"] = {
            "before": before, "after": after_z,
            "shrink": after_z["excess"] / before["excess"] if before["excess"] > 0 else None,
            "shrink_interval": shrink_interval(before, after_z)}
    doc["simulations"] = counter.runs
    return doc


def _effects(s: Score) -> dict[str, float]:
    return {c.name: v for c, v in zip(s.members, s.strengths, strict=True)}


def _rows(runs: Runs, idx: Sequence[int]) -> Runs:
    return {r: v[list(idx)] for r, v in runs.items()}


class _Counter:
    """The simulator, counting the runs the investigation asked of it (settings x seeds)."""

    def __init__(self, sim: EffectSimulator):
        self._sim = sim
        self.runs = 0

    @property
    def responses(self) -> tuple[str, ...]:
        return self._sim.responses

    def candidates(self) -> list[Any]:
        return self._sim.candidates()

    def simulate(self, settings: Any, effects: Mapping[str, float], seeds: Sequence[int]
                 ) -> Runs:
        self.runs += int(np.atleast_2d(settings).shape[0]) * len(seeds)
        return self._sim.simulate(settings, effects, seeds)

    def simulate_many(self, requests: Sequence[Request]) -> list[Runs]:
        out = simulate_many(self._sim, requests)
        self.runs += sum(int(np.atleast_2d(r[0]).shape[0]) * len(r[2]) for r in requests)
        return out


__all__ = ["SCHEMA", "Options", "Plan", "holdout_groups", "investigate", "plan"]
