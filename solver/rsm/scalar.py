"""Minimum and root of a function of one variable on an interval, for Box-Cox's lambda.

``scipy.optimize`` offers both, but importing it costs about 0.4 s of CPU, more than the
whole analysis of a study; Box-Cox runs in every analysis and needs only these two, on a
bracket it has already found (the minimum between grid neighbours, the interval limit
between the minimum and a point above the limit).
"""

from __future__ import annotations

import math
from collections.abc import Callable

_INV_PHI = (math.sqrt(5.0) - 1.0) / 2.0


def golden_minimum(f: Callable[[float], float], a: float, b: float, *, xtol: float) -> float:
    """A minimiser of ``f`` on [a, b] (unimodal there) to within ``xtol``, by golden sections."""
    c, d = b - _INV_PHI * (b - a), a + _INV_PHI * (b - a)
    fc, fd = f(c), f(d)
    while b - a > xtol:
        if fc <= fd:
            b, d, fd = d, c, fc
            c = b - _INV_PHI * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + _INV_PHI * (b - a)
            fd = f(d)
    return (a + b) / 2.0


def bisect_root(f: Callable[[float], float], a: float, b: float, *, xtol: float) -> float:
    """A root of ``f`` in [a, b], where ``f(a)`` and ``f(b)`` differ in sign, to ``xtol``."""
    fa = f(a)
    if fa == 0.0:
        return a
    if (fa > 0) == (f(b) > 0):
        raise ValueError("f(a) and f(b) must differ in sign")
    while b - a > xtol:
        m = (a + b) / 2.0
        fm = f(m)
        if fm == 0.0:
            return m
        if (fm > 0) == (fa > 0):
            a, fa = m, fm
        else:
            b = m
    return (a + b) / 2.0
