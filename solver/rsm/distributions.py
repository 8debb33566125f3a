"""The few distribution functions the analysis needs: F upper tail, Student t and normal
quantiles, the chi-square quantile of one degree of freedom.

Written here on the standard library because importing ``scipy`` (``scipy.special`` or
``scipy.stats``) costs about 0.3 s of CPU, several times the whole analysis of a study, and
``demdoe analyze`` should answer at once. The methods are the textbook ones: the regularised
incomplete beta function by its continued fraction (modified Lentz, with the symmetry
``I_x(a, b) = 1 - I_{1-x}(b, a)`` so the fraction converges fast), the t quantile by Newton's
method on the t distribution function safeguarded by bisection, the normal quantile from
:class:`statistics.NormalDist` (Wichura's AS 241). tests/solver/rsm/test_rsm_distributions.py
checks them against scipy.special to 1e-12 relative over the degrees of freedom and
probabilities the analysis meets. ``scipy.stats`` stays for what only it offers (the
non-central chi-square of exact tolerance intervals), imported where that is used.
"""

from __future__ import annotations

import math
from statistics import NormalDist

_EPS = 1e-16
_TINY = 1e-300
_MAX_TERMS = 10_000
_STANDARD_NORMAL = NormalDist()


def _beta_fraction(x: float, a: float, b: float) -> float:
    """The continued fraction of I_x(a, b) (without its prefactor), by modified Lentz."""
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > _TINY else _TINY)
    h = d
    for m in range(1, _MAX_TERMS):
        m2 = 2 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > _TINY else _TINY)
        c = 1.0 + aa / c
        c = c if abs(c) > _TINY else _TINY
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > _TINY else _TINY)
        c = 1.0 + aa / c
        c = c if abs(c) > _TINY else _TINY
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < _EPS:
            return h
    raise ArithmeticError(f"incomplete beta did not converge (x={x}, a={a}, b={b})")


def _beta_front(x: float, y: float, a: float, b: float) -> float:
    """x^a y^b / B(a, b) with y = 1 - x, in logs."""
    return math.exp(math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b)
                    + a * math.log(x) + b * math.log(y))


def beta_inc(a: float, b: float, x: float, y: float) -> tuple[float, float]:
    """(I_x(a, b), 1 - I_x(a, b)) with ``y = 1 - x`` given by the caller, computed without
    cancellation (``1 - x`` for x near 1 would keep few digits); each tail is computed
    directly where it is the small one."""
    if x <= 0.0:
        return 0.0, 1.0
    if y <= 0.0:
        return 1.0, 0.0
    front = _beta_front(x, y, a, b)
    if x < (a + 1.0) / (a + b + 2.0):
        lower = front * _beta_fraction(x, a, b) / a
        return lower, 1.0 - lower
    upper = front * _beta_fraction(y, b, a) / b
    return 1.0 - upper, upper


def f_sf(f: float, df1: float, df2: float) -> float:
    """P(F > f) for F(df1, df2): I_{df2 / (df2 + df1 f)}(df2 / 2, df1 / 2)."""
    if math.isnan(f):
        return math.nan
    if f <= 0.0:
        return 1.0
    if math.isinf(f):
        return 0.0
    total = df2 + df1 * f
    return beta_inc(df2 / 2.0, df1 / 2.0, df2 / total, df1 * f / total)[0]


def t_sf(t: float, df: float) -> float:
    """P(T > t) for t >= 0 (the upper tail, computed directly)."""
    total = df + t * t
    return 0.5 * beta_inc(df / 2.0, 0.5, df / total, t * t / total)[0]


def t_cdf(t: float, df: float) -> float:
    tail = t_sf(abs(t), df)
    return 1.0 - tail if t > 0 else tail


def _t_pdf(t: float, df: float) -> float:
    return math.exp(math.lgamma((df + 1.0) / 2.0) - math.lgamma(df / 2.0)
                    - 0.5 * math.log(df * math.pi)
                    - (df + 1.0) / 2.0 * math.log1p(t * t / df))


def _t_upper_quantile(p: float, df: float) -> float:
    """The t > 0 with P(T > t) = p (p < 0.5): Newton on the tail, kept inside a bracket
    by bisection. Working on the tail keeps the digits of small p (1 - p would lose them)."""
    lo, hi = 0.0, max(1.0, -norm_ppf(p))
    while t_sf(hi, df) > p:
        lo, hi = hi, hi * 4.0
    t = (lo + hi) / 2.0
    for _ in range(300):
        err = t_sf(t, df) - p  # decreasing in t
        if err > 0:
            lo = t
        else:
            hi = t
        new = t + err / _t_pdf(t, df)
        if not lo < new < hi:
            new = (lo + hi) / 2.0
        if abs(new - t) <= 4e-16 * abs(t) or hi - lo <= 4e-16 * hi:
            return new
        t = new
    return t


def t_ppf(q: float, df: float) -> float:
    """The q-quantile of Student's t with df degrees of freedom."""
    if math.isnan(q) or df <= 0:
        return math.nan
    if q == 0.5:
        return 0.0
    if q <= 0.0 or q >= 1.0:
        return math.copysign(math.inf, q - 0.5)
    if q < 0.5:
        return -_t_upper_quantile(q, df)
    return _t_upper_quantile(1.0 - q, df)


def norm_ppf(q: float) -> float:
    if not 0.0 < q < 1.0:
        return math.copysign(math.inf, q - 0.5) if q != 0.5 else 0.0
    return _STANDARD_NORMAL.inv_cdf(q)


def chi2_ppf_one_df(q: float) -> float:
    """The q-quantile of chi-square with one degree of freedom: ``z_{(1+q)/2}^2``."""
    z = norm_ppf((1.0 - q) / 2.0)  # the lower tail keeps the digits of q near 1
    return z * z
