"""The path of steepest ascent (or descent) from a first-order fit, and a new box on it.

When the optimum lies outside the first box, a practitioner fits the first-order model
y = b0 + sum b_i x_i (coded units) and moves along its gradient: the factor with the
largest |b_i| takes a step of ``step`` coded units, every other factor b_i / |b_max| times
that, so the steps in actual units are b_i / |b_max| * step * half-range_i (Montgomery,
*Design and Analysis of Experiments*, section 11.2, Example 11.1). Runs are made along the
path until the response stops improving; the next factorial is centred on the best of them
with the same half-ranges (:func:`new_box`).

The fit is the study's first-order model with its blocks, by the project's own least
squares; the path's predictions are that model's, meaningful only near the box.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from solver.data.results import ResultsTable
from solver.design.coding import to_actual
from solver.errors import InputError
from solver.rsm.fit import fit_terms
from solver.rsm.terms import model_terms
from solver.study.schema import Goal, Study


@dataclass(frozen=True)
class SteepestPath:
    response: str
    ascent: bool
    coefficients: NDArray[np.float64]  # b_1..b_k, coded units
    step_coded: NDArray[np.float64]  # (k,) one step of the path
    coded: NDArray[np.float64]  # (steps + 1, k), the origin first
    actual: NDArray[np.float64]
    predicted: NDArray[np.float64]  # first-order model along the path
    factors: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        return {
            "response": self.response,
            "direction": "ascent" if self.ascent else "descent",
            "coefficients": dict(zip(self.factors, self.coefficients.tolist(), strict=True)),
            "step_coded": dict(zip(self.factors, self.step_coded.tolist(), strict=True)),
            "path": [
                {"step": i, **dict(zip(self.factors, a.tolist(), strict=True)),
                 "predicted": float(p),
                 "inside_box": bool(np.all(np.abs(c) <= 1.0 + 1e-9))}
                for i, (c, a, p) in enumerate(zip(self.coded, self.actual, self.predicted,
                                                  strict=True))
            ],
        }


def _response(study: Study, name: str | None) -> tuple[str, bool]:
    if name is None:
        found = [r for r in study.responses if r.goal in (Goal.maximize, Goal.minimize)]
        if not found:
            raise InputError("no response to maximise or minimise", field="response",
                             hint="name one with --response")
        first = found[0]
        return first.name, first.goal is not Goal.minimize
    r = next((x for x in study.responses if x.name == name), None)
    if r is None:
        raise InputError(f"unknown response {name!r}", field="response",
                         hint=f"one of {[x.name for x in study.responses]}")
    if r.goal not in (Goal.maximize, Goal.minimize):
        raise InputError(f"{name} has goal {r.goal.value}: a path climbs or descends, it "
                         "needs maximize or minimize", field=f"responses.{name}.goal")
    return r.name, r.goal is Goal.maximize


def steepest_path(
    study: Study, table: ResultsTable, *, response: str | None = None, step: float = 1.0,
    steps: int = 10,
) -> SteepestPath:
    name, ascent = _response(study, response)
    if not 0 < step <= 10:
        raise InputError(f"step must be in (0, 10] coded units, got {step:g}", field="step")
    if not 1 <= steps <= 100:
        raise InputError(f"steps must be 1 to 100, got {steps}", field="steps")
    y = np.asarray(table.responses[name], dtype=float)
    keep = ~np.isnan(y)
    x = np.asarray(table.coded, dtype=float)[keep]
    k = x.shape[1]
    terms = model_terms(k, "linear")
    if keep.sum() <= len(terms):
        raise InputError(f"{int(keep.sum())} runs with a value cannot fit the first-order "
                         f"model's {len(terms)} terms with an error estimate",
                         field=f"responses.{name}")
    blocks = None if table.blocks is None else np.asarray(table.blocks)[keep]
    fit = fit_terms(x, y[keep], terms, blocks)
    if fit.aliased:
        raise InputError("the runs cannot estimate every main effect", field="results")
    b = np.asarray(fit.term_coef[1:], dtype=float)
    big = float(np.max(np.abs(b)))
    if not big > 0:
        raise InputError("the first-order model is flat: no direction to move in",
                         field=f"responses.{name}")
    delta = (1.0 if ascent else -1.0) * step * b / big
    coded = np.arange(steps + 1)[:, None] * delta[None, :]
    predicted = float(fit.term_coef[0]) + coded @ b
    return SteepestPath(name, ascent, b, delta, coded, to_actual(coded, study.factors),
                        predicted, tuple(f.name for f in study.factors))


def new_box(study: Study, centre: dict[str, float]) -> dict[str, Any]:
    """The study document with every factor's range moved to centre on ``centre`` (actual
    units), same half-ranges; fixed levels are dropped (they belonged to the old box)."""
    doc = study.model_dump(mode="json", exclude_unset=True)
    factors = []
    for f, raw in zip(study.factors, doc["factors"], strict=True):
        if f.name not in centre:
            raise InputError(f"the new centre has no value for {f.name}", field="centre")
        c = float(centre[f.name])
        raw = {**raw, "low": c - f.half_range, "high": c + f.half_range}
        raw.pop("levels", None)
        factors.append(raw)
    doc["factors"] = factors
    doc["name"] = f"{study.name}-box2"
    return doc
