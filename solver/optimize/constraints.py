"""Linear constraints of the study, moved from actual to coded units.

Engineers write constraints in the units they know (``rotor_speed - 2000 * forward_speed <= 200``);
the optimisers search the coded box. Coding is affine, so a linear constraint stays linear:
with ``x_f = centre_f + half_f * z_f``, ``sum c_f x_f`` becomes ``a . z + offset`` with
``a_f = c_f * half_f``. Each constraint is also checked against the box up front, because an
optimiser handed an empty feasible set returns a meaningless "best" point instead of failing.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from solver.errors import InputError
from solver.study.schema import Factor, LinearConstraint

FEAS_TOL = 1e-9


@dataclass(frozen=True)
class CodedConstraints:
    """``lower <= a @ z <= upper`` row by row (infinite where a side is absent)."""

    a: NDArray[np.float64]  # (m, k)
    lower: NDArray[np.float64]  # (m,)
    upper: NDArray[np.float64]  # (m,)

    @property
    def count(self) -> int:
        return int(self.a.shape[0])

    def as_inequalities(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``G @ z <= h`` with one row per finite side (pymoo's and linprog's form)."""
        rows, rhs = [], []
        for i in range(self.count):
            if np.isfinite(self.upper[i]):
                rows.append(self.a[i])
                rhs.append(self.upper[i])
            if np.isfinite(self.lower[i]):
                rows.append(-self.a[i])
                rhs.append(-self.lower[i])
        k = self.a.shape[1]
        return np.array(rows, dtype=float).reshape(-1, k), np.array(rhs, dtype=float)

    def excess(self, z: NDArray[np.float64]) -> NDArray[np.float64]:
        """``G @ z - h`` for each row of ``z`` (n, k) -> (n, inequalities); <= 0 is feasible."""
        g, h = self.as_inequalities()
        return np.atleast_2d(z) @ g.T - h

    def satisfied(self, z: NDArray[np.float64], tol: float = 1e-7) -> NDArray[np.bool_]:
        ex = self.excess(z)
        if ex.shape[1] == 0:
            return np.ones(ex.shape[0], dtype=bool)
        return np.all(ex <= tol, axis=1)


def to_coded_constraints(
    constraints: Sequence[LinearConstraint], factors: Sequence[Factor]
) -> CodedConstraints:
    """Convert and check: every constraint, and all of them together, must meet the box."""
    names = [f.name for f in factors]
    half = np.array([f.half_range for f in factors])
    centre = np.array([f.center for f in factors])
    k = len(factors)
    a = np.zeros((len(constraints), k))
    lo = np.full(len(constraints), -np.inf)
    hi = np.full(len(constraints), np.inf)
    for i, c in enumerate(constraints):
        coef = np.zeros(k)
        for name, value in c.coefficients.items():
            if name not in names:
                raise InputError(
                    f"unknown factor {name!r}; the factors are {names}",
                    field=f"optimizer.constraints.{i}.coefficients",
                )
            coef[names.index(name)] = value
        if not np.any(coef):
            raise InputError(
                "all coefficients are zero", field=f"optimizer.constraints.{i}.coefficients"
            )
        offset = float(coef @ centre)
        a[i] = coef * half
        if c.lower is not None:
            lo[i] = c.lower - offset
        if c.upper is not None:
            hi[i] = c.upper - offset
    coded = CodedConstraints(a, lo, hi)
    for i in range(coded.count):
        one = CodedConstraints(a[i : i + 1], lo[i : i + 1], hi[i : i + 1])
        if chebyshev_centre(one) is None:
            raise InputError(
                "this constraint excludes the whole factor box",
                field=f"optimizer.constraints.{i}",
                hint="check the sign of the coefficients and the limits, in actual units",
            )
    if coded.count > 1 and chebyshev_centre(coded) is None:
        raise InputError(
            "the constraints together exclude the whole factor box",
            field="optimizer.constraints",
            hint="each constraint meets the box alone; relax one of them",
        )
    return coded


def no_constraints(k: int) -> CodedConstraints:
    return CodedConstraints(np.zeros((0, k)), np.zeros(0), np.zeros(0))


def chebyshev_centre(c: CodedConstraints) -> NDArray[np.float64] | None:
    """The point of box and constraints farthest from every face, or None when empty.

    It is the most robust single start for a local search: strictly inside when the feasible
    set has an interior. A feasible set that is only a face (an equality written as two
    inequalities) still counts as feasible, with radius 0.
    """
    k = c.a.shape[1]
    g, h = c.as_inequalities()
    box_g = np.vstack([np.eye(k), -np.eye(k)])
    box_h = np.ones(2 * k)
    g_all = np.vstack([g, box_g]) if g.size else box_g
    h_all = np.concatenate([h, box_h]) if h.size else box_h
    norms = np.linalg.norm(g_all, axis=1)
    # variables (z, r): maximise r subject to g z + |g| r <= h, r >= 0
    cost = np.zeros(k + 1)
    cost[-1] = -1.0
    from scipy.optimize import linprog  # local: only studies with constraints need it

    res = linprog(
        cost,
        A_ub=np.column_stack([g_all, norms]),
        b_ub=h_all + FEAS_TOL,
        bounds=[(-1.0, 1.0)] * k + [(0.0, None)],
        method="highs",
    )
    if res.status != 0:
        return None
    return np.asarray(res.x[:k], dtype=float)
