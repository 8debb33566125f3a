"""Confirmation runs: does the machine do at the chosen setting what the models promise?

The right yardstick for the mean of m new runs is the prediction interval for a mean of m
observations, ``yhat +/- t * s * sqrt(1/m + h)``: it holds both the model's uncertainty at
the point (h, the leverage) and the scatter of m runs. A confidence interval is too narrow
(it ignores the run-to-run scatter) and the one-run prediction interval too wide for m > 1.

The check of measured results is the two-sided t test of "mean of the runs = prediction" that
this interval inverts: its p-value is one minus the confidence at which the interval's edge
reaches the measured mean. Finding it by inverting ``Surrogate.interval`` needs nothing of the
model but the protocol (no residual degrees of freedom or leverage exposed), and is exact for
any model whose interval is t-based.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from solver.data.results import ResultsTable
from solver.design.coding import to_actual, to_coded
from solver.errors import InputError
from solver.optimize.models import check_surrogates
from solver.optimize.surrogate import Surrogate
from solver.study.schema import Study

_BOX_TOL = 1e-9
_C_MIN, _C_MAX = 1e-12, 1.0 - 1e-12


def point_to_coded(
    study: Study, point: Mapping[str, float] | Sequence[float]
) -> NDArray[np.float64]:
    """The operating point (actual units, by name or in factor order) in coded units.

    Only points inside the factor box are accepted: outside it the models extrapolate and their
    intervals say nothing a confirmation could test.
    """
    names = [f.name for f in study.factors]
    if isinstance(point, Mapping):
        unknown = sorted(set(point) - set(names))
        if unknown:
            raise InputError(f"unknown factor(s) {unknown}; the factors are {names}",
                             field="point")
        absent = [n for n in names if n not in point]
        if absent:
            raise InputError(f"no value for factor(s) {absent}", field="point")
        actual = np.array([float(point[n]) for n in names])
    else:
        actual = np.asarray(point, dtype=float).ravel()
        if actual.size != len(names):
            raise InputError(f"{actual.size} values for {len(names)} factors {names}",
                             field="point")
    if not np.all(np.isfinite(actual)):
        raise InputError("the point must hold finite numbers", field="point")
    z = to_coded(actual, study.factors)
    for f, zi, xi in zip(study.factors, z, actual, strict=True):
        if abs(zi) > 1.0 + _BOX_TOL:
            raise InputError(
                f"{xi:g} {f.unit} is outside the factor range {f.low:g}..{f.high:g}",
                field=f"point.{f.name}",
                hint="confirm a setting inside the box the models were fitted on",
            )
    return np.asarray(np.clip(z, -1.0, 1.0), dtype=float)


def _half_width(s: Surrogate, z: NDArray[np.float64], confidence: float, m: int) -> float:
    lo, hi = s.interval(z[None, :], kind="prediction", confidence=confidence, m=m)
    return float(hi[0] - lo[0]) / 2.0


def t_test_p_value(s: Surrogate, z: NDArray[np.float64], difference: float, n: int) -> float:
    """Two-sided p of "the mean of n runs equals the prediction", from the interval alone."""
    gap = abs(difference)
    if gap == 0.0:
        return 1.0
    if _half_width(s, z, _C_MAX, n) <= gap:
        return 0.0
    if _half_width(s, z, _C_MIN, n) >= gap:
        return 1.0
    from scipy.optimize import brentq  # local: start-up time of the other commands

    c = brentq(lambda c: _half_width(s, z, c, n) - gap, _C_MIN, _C_MAX, xtol=1e-14, rtol=1e-12)
    return float(1.0 - c)


def _measured_values(
    study: Study, measured: Mapping[str, Sequence[float]]
) -> dict[str, list[float]]:
    names = [r.name for r in study.responses]
    out: dict[str, list[float]] = {}
    for name, values in measured.items():
        if name not in names:
            raise InputError(f"unknown response {name!r}; the responses are {names}",
                             field=f"measured.{name}")
        vals = [float(v) for v in values]
        if not vals:
            raise InputError("no measured values", field=f"measured.{name}")
        if not all(np.isfinite(vals)):
            raise InputError("measured values must be finite numbers", field=f"measured.{name}")
        out[name] = vals
    return out


def confirm(
    study: Study,
    surrogates: Sequence[Surrogate],
    point: Mapping[str, float] | Sequence[float],
    m: int,
    measured: Mapping[str, Sequence[float]] | None = None,
) -> dict[str, Any]:
    """Per response, the prediction at ``point`` and the interval the mean of ``m`` runs
    should fall in; with ``measured`` results, whether their mean does.

    Returns ``{point, point_coded, m, confidence, responses: {name: {value, pi_low, pi_high}}}``;
    a response with measured values also gets ``measured_n``, ``measured_mean``,
    ``measured_std_dev`` (null for one run), ``measured_pi_low``/``measured_pi_high`` (the
    interval for the number of runs measured), ``inside``, ``difference`` (mean - prediction),
    ``relative_difference_pct``, ``p_value`` (two-sided t test) and ``consistent``
    (p >= 1 - confidence; the same verdict as ``inside``).

    When the number of measured values differs from ``m`` the check uses the interval for the
    number actually measured (a run that failed on the field must not tighten the test).
    """
    if isinstance(m, bool) or not isinstance(m, int | np.integer) or m < 1:
        raise InputError(f"the number of confirmation runs must be a whole number >= 1, not {m!r}",
                         field="m")
    check_surrogates(study, surrogates)
    z = point_to_coded(study, point)
    conf = study.model.confidence
    values = _measured_values(study, measured) if measured is not None else {}
    responses: dict[str, Any] = {}
    for s in surrogates:
        pred = float(np.asarray(s.predict(z[None, :]), dtype=float)[0])
        lo, hi = s.interval(z[None, :], kind="prediction", confidence=conf, m=int(m))
        entry: dict[str, Any] = {"value": pred, "pi_low": float(lo[0]), "pi_high": float(hi[0])}
        if s.name in values:
            vals = values[s.name]
            n = len(vals)
            mean = float(np.mean(vals))
            lo_n, hi_n = s.interval(z[None, :], kind="prediction", confidence=conf, m=n)
            p = t_test_p_value(s, z, mean - pred, n)
            entry.update(
                measured_n=n,
                measured_mean=mean,
                measured_std_dev=float(np.std(vals, ddof=1)) if n > 1 else None,
                measured_pi_low=float(lo_n[0]),
                measured_pi_high=float(hi_n[0]),
                inside=bool(lo_n[0] <= mean <= hi_n[0]),
                difference=mean - pred,
                relative_difference_pct=(mean - pred) / pred * 100.0 if pred != 0 else None,
                p_value=p,
                consistent=bool(p >= 1.0 - conf),
            )
        responses[s.name] = entry
    actual = to_actual(z, study.factors)
    return {
        "point": {f.name: float(v) for f, v in zip(study.factors, actual, strict=True)},
        "point_coded": {f.name: float(v) for f, v in zip(study.factors, z, strict=True)},
        "m": int(m),
        "confidence": conf,
        "responses": responses,
    }


def confirm_table(study: Study, surrogates: Sequence[Surrogate],
                  table: ResultsTable) -> dict[str, Any]:
    """A measured data set (e.g. confirmation runs near the optimum) against the models:
    its rows pooled by setting (equal factor values), each setting checked by
    :func:`confirm` with the runs measured there.

    Returns ``{confidence, points: [...]}``, one entry per setting in the table's order:
    :func:`confirm`'s document plus ``rows`` (the table's run ids pooled); a setting outside
    the factor box instead has ``error`` ({field, message, hint}) and no prediction, since
    the models' intervals say nothing there.
    """
    names = [f.name for f in study.factors]
    groups: dict[tuple[float, ...], list[int]] = {}
    for i, row in enumerate(table.actual):
        groups.setdefault(tuple(float(v) for v in row), []).append(i)
    points: list[dict[str, Any]] = []
    for setting, rows in groups.items():
        point = dict(zip(names, setting, strict=True))
        measured = {}
        for name, y in table.responses.items():
            vals = [float(v) for v in y[rows] if not np.isnan(v)]
            if vals:
                measured[name] = vals
        ids = [table.run_ids[i] for i in rows]
        try:
            doc = confirm(study, surrogates, point, len(rows), measured=measured)
        except InputError as err:
            points.append({"point": point, "rows": ids, "error": err.as_dict()})
            continue
        points.append({**doc, "rows": ids})
    return {"confidence": study.model.confidence, "points": points}
