"""Polishing a desirability optimum exactly, kinks included.

D is not smooth where a response reaches the limit at which its d saturates (d = 1 at a
maximise goal's upper limit, at a minimise goal's lower limit, at a target): the best
setting very often sits exactly on such a kink, and a gradient method on D itself stops just
short of it (on the reference study 0.5 rpm short, D 0.98192046 against 0.98192142).

The smooth reformulation: with ``u_i = ln d_i`` as extra variables, maximise
``sum r_i u_i / sum r_i`` (= ln D) subject to ``exp(u_i / w_i) <= ramp_i(z)`` for each piece
of each response's ramp (the rising and the falling side of a target) and ``u_i <= 0``.
Every function in it is smooth, the kink becomes an active constraint, and SLSQP converges
to the maximum to the solver's tolerance. Only a start with D > 0 is polished; the result
replaces the start only when its D, recomputed from the plain definition, is not lower.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from solver.optimize.constraints import CodedConstraints
from solver.optimize.models import ResponseModels
from solver.study.schema import Goal

_STEP = 1e-6
_U_FLOOR = -60.0  # d = e^-60: far below any reported desirability


@dataclass(frozen=True)
class Piece:
    """One smooth piece ``exp(u_i / exponent) <= base + slope * (y_i - anchor)``."""

    response: int
    anchor: float
    slope: float
    exponent: float
    base: float = 0.0

    def ramp(self, y: float) -> float:
        return self.base + self.slope * (y - self.anchor)


def _pieces(models: ResponseModels) -> list[Piece]:
    out: list[Piece] = []
    for i in models.active:
        s = models.specs[i]
        lo, hi = s.low, s.high
        if s.goal is Goal.maximize:
            out.append(Piece(i, lo, 1.0 / s.span, s.weight))
        elif s.goal is Goal.minimize:
            out.append(Piece(i, hi, -1.0 / s.span, s.weight))
        elif s.goal is Goal.target:
            assert s.target is not None
            t = s.target
            if t > lo:
                out.append(Piece(i, lo, 1.0 / (t - lo), s.weight))
            if hi > t:
                out.append(Piece(i, hi, -1.0 / (hi - t), s.weight_upper))
        else:  # in_range: d is 1 inside, so u = 0 and the limits are plain constraints
            out.append(Piece(i, lo, 1.0 / s.span, 1.0, base=1.0))
            out.append(Piece(i, hi, -1.0 / s.span, 1.0, base=1.0))
    return out


def _jacobian_y(models: ResponseModels, z: NDArray[np.float64]) -> NDArray[np.float64]:
    """d y_i / d z_j by central differences, one batched model call: (responses, k)."""
    k = z.size
    eye = np.eye(k) * _STEP
    y = models.predict(np.vstack([z + eye, z - eye]))
    return np.asarray((y[:k] - y[k:]).T / (2.0 * _STEP), dtype=float)


def polish(
    models: ResponseModels, z0: NDArray[np.float64], constraints: CodedConstraints
) -> NDArray[np.float64]:
    """The maximum of D near ``z0`` (coded); ``z0`` itself when it cannot be improved."""
    z0 = np.asarray(z0, dtype=float)
    y0 = models.predict(z0[None, :])
    d_start = float(models.overall_d(y0)[0])
    if not d_start > 0.0:
        return z0
    k = models.k
    act = models.active
    slot = {i: j for j, i in enumerate(act)}
    r = np.array([models.specs[i].importance for i in act], dtype=float)
    pieces = _pieces(models)
    d0 = models.individual_d(y0)[0]
    u0 = np.array([max(np.log(max(d0[i], 1e-300)), _U_FLOOR) for i in act]) - 1e-12
    v0 = np.concatenate([z0, np.minimum(u0, 0.0)])

    def objective(v: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        g = np.zeros(v.size)
        g[k:] = -r / r.sum()
        return float(g[k:] @ v[k:]), g

    def cons(v: NDArray[np.float64]) -> NDArray[np.float64]:
        y = models.predict(v[None, :k])[0]
        return np.array([pc.ramp(float(y[pc.response]))
                         - np.exp(v[k + slot[pc.response]] / pc.exponent) for pc in pieces],
                        dtype=float)

    def cons_jac(v: NDArray[np.float64]) -> NDArray[np.float64]:
        jy = _jacobian_y(models, v[:k])
        jac = np.zeros((len(pieces), v.size))
        for row, pc in enumerate(pieces):
            col = k + slot[pc.response]
            jac[row, :k] = pc.slope * jy[pc.response]
            jac[row, col] = -np.exp(v[col] / pc.exponent) / pc.exponent
        return jac

    spec: list[dict[str, object]] = [{"type": "ineq", "fun": cons, "jac": cons_jac}]
    if constraints.count:
        gm, h = constraints.as_inequalities()
        full = np.hstack([gm, np.zeros((gm.shape[0], len(act)))])
        spec.append({"type": "ineq", "fun": lambda v: h - full @ v, "jac": lambda v: -full})
    bounds = [(-1.0, 1.0)] * k + [(_U_FLOOR, 0.0)] * len(act)
    res = minimize(objective, v0, jac=True, method="SLSQP", bounds=bounds, constraints=spec,
                   options={"maxiter": 300, "ftol": 1e-15})
    z = np.clip(np.asarray(res.x[:k], dtype=float), -1.0, 1.0)
    if constraints.count and not constraints.satisfied(z[None, :], tol=1e-9)[0]:
        return z0
    d_new = float(models.overall_d(models.predict(z[None, :]))[0])
    return z if d_new >= d_start else z0
