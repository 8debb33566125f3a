"""The adaptive loop as one pure function of the runs made so far.

``decide`` is given the completed runs (coded settings, responses, the batch each belonged
to) and how many runs exist in all (``spent``, failed ones included: they cost a
simulation), and answers either "run these points next" or "stop, because ...". Nothing is
remembered between calls: every random choice is seeded from the study's seed and the number
of runs, so a restarted service that asks again gets the same answer.

Stopping rule: after each batch the optimum of the GP means' overall desirability is found
again (its location in coded units and its D). The study is *stable* when, over the last
``patience`` batches, the location moved less than ``tolerance.location`` (largest factor)
and D less than ``tolerance.desirability`` each time. It stops when stable, or when the
budget is spent, and says which.
"""

from __future__ import annotations

from collections.abc import Mapping, MutableMapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from solver.adaptive.acquisition import (
    expected_hypervolume_improvement,
    expected_improvement_d,
    pareto_front,
)
from solver.adaptive.choice import DEFAULT_OPTIMUM_RULE, DEFAULT_RULE, Rule, fit_response
from solver.adaptive.posterior import Posterior
from solver.design.coding import to_actual
from solver.design.d_optimal import coordinate_exchange
from solver.errors import InputError
from solver.optimize.constraints import to_coded_constraints
from solver.optimize.models import ResponseModels
from solver.optimize.search import desirability_search
from solver.optimize.starts import space_filling
from solver.rsm.terms import model_matrix, model_terms
from solver.study.adaptive_options import Acquisition, Tolerance
from solver.study.schema import DesignType, Study

LOCAL_FRACTION = 0.25  # candidates drawn near the current optimum, the rest space-filling
LOCAL_SD = 0.15  # coded units
CANDIDATES = 2000  # points the acquisition is evaluated on, per pick
SAMPLES = 256  # Monte-Carlo draws of the GP posteriors
DEFAULT_MAX_BATCH = 8

I_REGION_HALF_WIDTH = 0.5  # coded: the region of interest of ``quad_i`` around the optimum
I_REGION_POINTS = 256  # Sobol' points its average prediction variance is taken over

Placement = Literal["ei", "alternate", "quad_d", "quad_i"]
PLACEMENTS: tuple[Placement, ...] = ("ei", "alternate", "quad_d", "quad_i")


@dataclass(frozen=True)
class Observation:
    """One completed run: coded settings, its responses (by name), its batch (0 = initial)."""

    coded: tuple[float, ...]
    values: Mapping[str, float]
    batch: int


@dataclass(frozen=True)
class Optimum:
    """The surrogates' best overall desirability after ``n_runs`` runs (their means: the
    prediction of the mean response, never a noisy observation), and which surrogate each
    response had (``gp`` or ``quadratic``)."""

    coded: NDArray[np.float64]
    actual: dict[str, float]
    desirability: float
    predictions: dict[str, float]
    n_runs: int
    models: dict[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"n_runs": self.n_runs, "factors": dict(self.actual),
                "factors_coded": [float(v) for v in self.coded],
                "desirability": self.desirability, "predictions": dict(self.predictions),
                "models": dict(self.models)}


@dataclass(frozen=True)
class Decision:
    action: Literal["run", "stop"]
    points: NDArray[np.float64]  # (m, k) coded; empty when stopping
    reason: Literal["explore", "stable", "budget"]
    message: str
    optimum: Optimum | None
    checkpoints: list[Optimum] = field(default_factory=list)
    acquisition: str = "ei"

    def to_dict(self) -> dict[str, Any]:
        return {"action": self.action, "reason": self.reason, "message": self.message,
                "points_coded": self.points.tolist(), "acquisition": self.acquisition,
                "optimum": None if self.optimum is None else self.optimum.to_dict(),
                "checkpoints": [c.to_dict() for c in self.checkpoints]}


@dataclass(frozen=True)
class Settings:
    budget: int
    tolerance: Tolerance
    acquisition: Literal["ei", "ehvi"]
    max_batch: int
    candidates: int
    samples: int
    seed: int


def settings_of(study: Study) -> Settings:
    d = study.design
    if d.type is not DesignType.adaptive or d.budget is None:
        raise InputError("not an adaptive study", field="design.type", hint="type: adaptive")
    acq = d.acquisition or Acquisition.auto
    if acq is Acquisition.auto:
        acq = Acquisition.ehvi if study.optimizer.method == "nsga2" else Acquisition.ei
    active = [r for r in study.responses if r.goal.value != "none"]
    if acq is Acquisition.ehvi and len(active) < 2:
        raise InputError("expected hypervolume improvement needs two or more responses with "
                         "goals", field="design.acquisition", hint="use ei")
    return Settings(d.budget, d.tolerance or Tolerance(),
                    "ehvi" if acq is Acquisition.ehvi else "ei",
                    d.max_batch or DEFAULT_MAX_BATCH, CANDIDATES, SAMPLES, d.seed)


def _arrays(study: Study, obs: Sequence[Observation]
            ) -> tuple[NDArray[np.float64], dict[str, NDArray[np.float64]]]:
    x = np.array([o.coded for o in obs], dtype=float).reshape(len(obs), len(study.factors))
    ys = {r.name: np.array([float(o.values[r.name]) for o in obs]) for r in study.responses}
    return x, ys


def _ranges(ys: Mapping[str, NDArray[np.float64]]) -> dict[str, tuple[float, float]]:
    return {n: (float(np.min(v)), float(np.max(v))) for n, v in ys.items()}


def fit_models(study: Study, obs: Sequence[Observation], ranges: Mapping[str, tuple[float, float]],
               seed: int, rule: Rule = DEFAULT_RULE) -> tuple[list[Posterior], ResponseModels]:
    x, ys = _arrays(study, obs)
    gps = [fit_response(r.name, x, ys[r.name], seed=seed, rule=rule) for r in study.responses]
    return gps, ResponseModels.from_study(study, gps, ranges)


def _optimum(study: Study, models: ResponseModels, x: NDArray[np.float64], seed: int,
             gps: Sequence[Posterior] = ()) -> Optimum:
    constraints = to_coded_constraints(study.optimizer.constraints, study.factors)
    found = desirability_search(models, constraints, starts=4, seed=seed, top=1,
                                design_points=x).solutions[0]
    coded = np.array([found.factors_coded[f.name] for f in study.factors])
    return Optimum(coded, dict(found.factors), float(found.desirability),
                   {k: p.value for k, p in found.predictions.items()}, len(x),
                   {g.name: g.kind for g in gps})


@dataclass(frozen=True)
class Checkpoint:
    """The optimum after a prefix of the runs, and the GPs it was found on."""

    optimum: Optimum
    gps: tuple[Posterior, ...]


def _checkpoint(study: Study, obs: Sequence[Observation],
                ranges: Mapping[str, tuple[float, float]], seed: int,
                rule: Rule = DEFAULT_RULE, optimum_rule: Rule = DEFAULT_OPTIMUM_RULE
                ) -> Checkpoint:
    """The surrogates chosen by ``rule`` (they place the next runs) and the optimum of
    those chosen by ``optimum_rule``."""
    gps, models = fit_models(study, obs, ranges, seed, rule)
    rec, rec_models = gps, models
    if optimum_rule != rule:
        rec, rec_models = fit_models(study, obs, ranges, seed, optimum_rule)
    x, _ = _arrays(study, obs)
    return Checkpoint(_optimum(study, rec_models, x, seed, rec), tuple(gps))


def recommend(study: Study, obs: Sequence[Observation],
              ranges: Mapping[str, tuple[float, float]] | None = None) -> Optimum:
    """The optimum of the surrogates' means fitted to ``obs`` (the default rules')."""
    s = settings_of(study)
    with threadpool_limits(limits=1, user_api="blas"):
        return _checkpoint(study, obs, ranges or _ranges(_arrays(study, obs)[1]),
                           s.seed).optimum


CacheKey = tuple[int, tuple[tuple[str, float, float], ...], str, str]
Cache = MutableMapping[CacheKey, Checkpoint]


def checkpoints(study: Study, obs: Sequence[Observation], count: int,
                cache: Cache | None = None, rule: Rule = DEFAULT_RULE,
                optimum_rule: Rule = DEFAULT_OPTIMUM_RULE) -> list[Checkpoint]:
    """The optimum after each of the last ``count`` batches (oldest first); desirability
    limits that default to the observed range use the range of *all* runs, so every
    checkpoint is judged on the same scale."""
    ranges = _ranges(_arrays(study, obs)[1])
    seed = settings_of(study).seed
    batches = sorted({o.batch for o in obs})[-count:]
    out = []
    for b in batches:
        prefix = [o for o in obs if o.batch <= b]
        key = (len(prefix), tuple((n, lo, hi) for n, (lo, hi) in sorted(ranges.items())), rule,
               optimum_rule)
        cp = cache.get(key) if cache is not None else None
        if cp is None:
            cp = _checkpoint(study, prefix, ranges, seed, rule, optimum_rule)
            if cache is not None:
                cache[key] = cp
        out.append(cp)
    return out


def is_stable(cps: Sequence[Optimum], tol: Tolerance) -> bool:
    if len(cps) < tol.patience + 1:
        return False
    pairs = zip(cps[-tol.patience - 1:-1], cps[-tol.patience:], strict=True)
    return all(
        float(np.max(np.abs(b.coded - a.coded))) <= tol.location
        and abs(b.desirability - a.desirability) <= tol.desirability
        for a, b in pairs
    )


def _candidates(k: int, n: int, centre: NDArray[np.float64], rng: np.random.Generator,
                seed: int) -> NDArray[np.float64]:
    n_local = int(n * LOCAL_FRACTION)
    far = space_filling(n - n_local, k, seed=seed, sampler="sobol")
    near = np.clip(centre[None, :] + rng.normal(0.0, LOCAL_SD, (n_local, k)), -1.0, 1.0)
    return np.vstack([far, near, centre[None, :]])


def next_batch(study: Study, obs: Sequence[Observation], size: int, last: Checkpoint,
               s: Settings, placement: Placement = "ei") -> NDArray[np.float64]:
    """``size`` points by greedy batch selection: each pick's responses are assumed to come
    out at the GP means ("kriging believer") before the next pick. With ``alternate`` the
    D-optimal picks come first, the acquisition's after them. With ``quad_d`` / ``quad_i``
    a pick made while every response's placing surrogate is the quadratic is the
    quadratic's own augmentation (:func:`_quadratic_pick`), the others the acquisition's."""
    x, ys = _arrays(study, obs)
    ranges = _ranges(ys)
    seed = s.seed * 7919 + len(obs)
    rng = np.random.default_rng(seed)
    gps = list(last.gps)
    optimum = last.optimum
    models = ResponseModels.from_study(study, gps, ranges)
    z = rng.standard_normal((s.samples, len(gps)))
    constraints = to_coded_constraints(study.optimizer.constraints, study.factors)
    picks: list[NDArray[np.float64]] = []
    x_all = x.copy()
    y_all = np.column_stack([ys[r.name] for r in study.responses])
    n_d = _d_optimal_count(obs, size, placement)
    if n_d:
        new = _d_optimal_points(x_all, n_d, seed)
        if constraints.count:
            new = new[constraints.satisfied(new, tol=1e-9)]
        for pick in new:
            picks.append(pick)
            fake = np.array([gp.predict(pick[None, :])[0] for gp in gps])
            x_all = np.vstack([x_all, pick])
            y_all = np.vstack([y_all, fake])
        if len(new):
            gps = [gp.conditioned(x_all, y_all[:, j]) for j, gp in enumerate(gps)]
            models = ResponseModels.from_study(study, gps, ranges)
    for i in range(len(picks), size):
        cand = _candidates(len(study.factors), s.candidates, optimum.coded, rng, seed + i)
        if constraints.count:
            ok = constraints.satisfied(cand, tol=1e-9)
            cand = cand[ok] if ok.any() else cand
        chosen: NDArray[np.float64] | None = None
        if placement in ("quad_d", "quad_i") and all(gp.kind == "quadratic" for gp in gps):
            chosen = _quadratic_pick(x_all, cand, optimum.coded, placement, seed + i)
            if constraints.count and not constraints.satisfied(chosen[None, :], tol=1e-9)[0]:
                chosen = None  # a D-optimal grid point outside the constraints
        if chosen is None:
            means = np.column_stack([gp.predict(x_all) for gp in gps])
            if s.acquisition == "ehvi":
                act = models.active
                front = pareto_front(models.individual_d(means)[:, act])
                screen = _screen(models, gps, cand, s.samples // 4)
                score = expected_hypervolume_improvement(models, gps, cand[screen], front,
                                                         z[: max(16, s.samples // 4)])
                cand = cand[screen]
            else:
                best = float(np.max(models.overall_d(means)))
                score = expected_improvement_d(models, gps, cand, best, z)
            if not np.max(score) > 0:  # nothing to gain anywhere: fill the emptiest space
                dist = np.min(np.linalg.norm(cand[:, None, :] - x_all[None, :, :], axis=2), axis=1)
                score = dist
            chosen = cand[int(np.argmax(score))]
        pick = chosen
        picks.append(pick)
        fake = np.array([gp.predict(pick[None, :])[0] for gp in gps])
        x_all = np.vstack([x_all, pick])
        y_all = np.vstack([y_all, fake])
        gps = [gp.conditioned(x_all, y_all[:, j]) for j, gp in enumerate(gps)]
        models = ResponseModels.from_study(study, gps, ranges)
    return np.array(picks)


def _d_optimal_count(obs: Sequence[Observation], size: int, placement: Placement) -> int:
    """How many of the batch's ``size`` picks go to the quadratic's D-criterion: none, or
    (``alternate``) every other pick of the study after the initial design, counted over
    the whole study so that batches of one alternate too and a restarted service agrees."""
    if placement != "alternate":
        return 0
    first = len(obs) - sum(o.batch == 0 for o in obs)
    return sum((first + i) % 2 == 0 for i in range(size))


def _d_optimal_points(x: NDArray[np.float64], n: int, seed: int) -> NDArray[np.float64]:
    """``n`` runs that, added to ``x``, maximise det(X'X) of the quadratic model: the
    project's D-optimal augmentation (coordinate exchange over -1, 0, +1)."""
    terms = model_terms(x.shape[1], "quadratic")
    new, _ = coordinate_exchange(x, np.ones(len(x), dtype=np.int64), n, terms, new_block=1,
                                 starts=4, seed=seed)
    return new


def _quadratic_pick(x: NDArray[np.float64], cand: NDArray[np.float64],
                    centre: NDArray[np.float64], placement: Placement, seed: int
                    ) -> NDArray[np.float64]:
    """The next run as response-surface practice would add it once the quadratic is
    judged adequate: ``quad_d`` the run that maximises det(X'X) of the quadratic over the
    3^k grid (the D-optimal augmentation of ``demdoe augment``), ``quad_i`` the candidate
    (``cand``, which already satisfy the constraints) that most lowers the quadratic's
    average prediction variance over the region of interest, the box of half-width
    ``I_REGION_HALF_WIDTH`` around the predicted optimum ``centre`` (I-optimality, local:
    the recommendation is read there). Expected improvement on a quadratic posterior keeps
    sampling at its optimum, which pins the bowl less well (docs/adaptive.md). The caller
    checks the D-optimal run against the constraints (and falls back to the acquisition)."""
    if placement == "quad_d":
        return np.asarray(_d_optimal_points(x, 1, seed)[0], dtype=float)
    k = x.shape[1]
    terms = model_terms(k, "quadratic")
    info = model_matrix(x, terms)
    inv = np.linalg.pinv(info.T @ info)
    lo = np.maximum(centre - I_REGION_HALF_WIDTH, -1.0)
    hi = np.minimum(centre + I_REGION_HALF_WIDTH, 1.0)
    unit = (space_filling(I_REGION_POINTS, k, seed=seed, sampler="sobol") + 1.0) / 2.0
    region = model_matrix(lo + unit * (hi - lo), terms)
    rows = model_matrix(cand, terms)
    # adding run c lowers sum_z f_z'(M + f_c f_c')^-1 f_z by sum_z (f_z' M^-1 f_c)^2
    # / (1 + f_c' M^-1 f_c) (Sherman-Morrison): the candidate with the largest drop
    cross = region @ inv @ rows.T
    lever = np.einsum("ij,jk,ik->i", rows, inv, rows)
    drop = np.sum(cross**2, axis=0) / (1.0 + lever)
    return np.asarray(cand[int(np.argmax(drop))], dtype=float)


def _screen(models: ResponseModels, gps: Sequence[Posterior], cand: NDArray[np.float64],
            n: int) -> NDArray[np.intp]:
    """The ``n`` candidates with the highest optimistic D (mean + 2 sd per response, in
    the direction of its goal): EHVI per candidate is costly, the screen keeps the ones
    that could improve the front."""
    posterior = [gp.mean_sd(cand) for gp in gps]
    up = np.column_stack([m + 2 * sd for m, sd in posterior])
    dn = np.column_stack([m - 2 * sd for m, sd in posterior])
    d_up = np.fmax(models.individual_d(up), models.individual_d(dn))
    score = np.nansum(d_up, axis=1)
    return np.argsort(-score, kind="stable")[: max(n, 1)]


def decide(study: Study, observations: Sequence[Observation], *, spent: int, free: int,
           cache: Cache | None = None, placement: Placement = "ei",
           rule: Rule = DEFAULT_RULE, optimum_rule: Rule = DEFAULT_OPTIMUM_RULE) -> Decision:
    """The next step of the adaptive study after ``observations`` (completed runs).

    ``cache`` may keep the checkpoints' optima between calls (a pure speed-up: each is a
    function of its runs). One BLAS thread, as in :mod:`solver.pipeline`: the matrices are
    tiny and threads only contend.

    ``placement``: ``ei`` (every pick by the acquisition: what a study does) or
    ``alternate`` (every other pick D-optimal for the quadratic, the project's coordinate
    exchange, the rest by the acquisition), ``quad_d`` / ``quad_i`` (while every
    response's placing surrogate is the quadratic, each pick is the quadratic's D-optimal
    augmentation, or the one that most lowers its average prediction variance around the
    predicted optimum; otherwise the acquisition's). These are reachable only from
    ``bench.adaptive --placement``: measured and not adopted (docs/adaptive.md).

    ``rule``: how each response's surrogate is chosen for placing the next runs
    (``solver.adaptive.choice``), ``optimum_rule`` for finding the optimum (the stopping
    rule's, the report's); a study uses the defaults, the others are reachable from
    ``bench.adaptive --choice`` and ``--optimum-choice``.
    """
    with threadpool_limits(limits=1, user_api="blas"):
        return _decide(study, observations, spent=spent, free=free, cache=cache,
                       placement=placement, rule=rule, optimum_rule=optimum_rule)


def _decide(study: Study, observations: Sequence[Observation], *, spent: int, free: int,
            cache: Cache | None, placement: Placement, rule: Rule,
            optimum_rule: Rule) -> Decision:
    s = settings_of(study)
    if not observations:
        raise InputError("no completed run to learn from: every run of the study failed",
                         field="runs", hint="look at the runs' logs")
    tol = s.tolerance
    cps = checkpoints(study, observations, tol.patience + 1, cache, rule, optimum_rule)
    optimum = cps[-1].optimum
    if is_stable([c.optimum for c in cps], tol):
        return Decision("stop", np.empty((0, len(study.factors))), "stable",
                        f"the optimum is stable: over the last {tol.patience} batch(es) it "
                        f"moved less than {tol.location:g} (coded) and its desirability less "
                        f"than {tol.desirability:g}; {spent} of {s.budget} simulations used",
                        optimum, [c.optimum for c in cps], s.acquisition)
    size = min(free, s.max_batch, s.budget - spent)
    if size <= 0:
        return Decision("stop", np.empty((0, len(study.factors))), "budget",
                        f"the budget of {s.budget} simulations is spent; the optimum was not "
                        "yet stable within the tolerances", optimum,
                        [c.optimum for c in cps], s.acquisition)
    points = next_batch(study, observations, size, cps[-1], s, placement)
    return Decision("run", points, "explore",
                    f"{len(points)} run(s) chosen by {s.acquisition.upper()}", optimum,
                    [c.optimum for c in cps], s.acquisition)


def actual_points(study: Study, coded: NDArray[np.float64]) -> list[dict[str, float]]:
    """Coded points as the ``{factor: value}`` settings a run is queued with."""
    act = to_actual(np.atleast_2d(coded), study.factors)
    return [{f.name: float(v) for f, v in zip(study.factors, row, strict=True)} for row in act]
