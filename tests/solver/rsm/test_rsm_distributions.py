"""The analysis's own distribution functions (solver/rsm/distributions.py, written to keep
scipy out of start-up) against scipy.special, over the degrees of freedom and probabilities
an analysis meets."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import special

from solver.rsm.distributions import chi2_ppf_one_df, f_sf, norm_ppf, t_cdf, t_ppf

DF = [1, 2, 3, 4, 5, 7, 10, 16, 30, 57, 120, 400]
F_VALUES = [1e-6, 0.01, 0.3, 1.0, 2.5, 7.0, 30.0, 300.0, 4e3, 1e5]
P_VALUES = [1e-10, 1e-6, 0.001, 0.01, 0.025, 0.05, 0.1, 0.3, 0.5, 0.7, 0.9, 0.95, 0.975,
            0.995, 0.9999, 1 - 1e-9]


@pytest.mark.parametrize("df1", DF)
def test_f_upper_tail(df1: int) -> None:
    for df2 in DF:
        for f in F_VALUES:
            want = float(special.fdtrc(df1, df2, f))
            got = f_sf(f, df1, df2)
            assert got == pytest.approx(want, rel=1e-12, abs=1e-300), (df1, df2, f)


@pytest.mark.parametrize("df", DF)
def test_t_quantile_and_cdf(df: int) -> None:
    for q in P_VALUES:
        want = float(special.stdtrit(df, q))
        assert t_ppf(q, df) == pytest.approx(want, rel=1e-12), (df, q)
    for t in [-40.0, -3.0, -0.5, 0.0, 0.7, 2.2, 9.0, 150.0]:
        assert t_cdf(t, df) == pytest.approx(float(special.stdtr(df, t)), rel=1e-12), (df, t)


def test_normal_and_chi2_one_df_quantiles() -> None:
    for q in P_VALUES:
        assert norm_ppf(q) == pytest.approx(float(special.ndtri(q)), rel=1e-12, abs=1e-15)
        want = float(special.chdtri(1, 1.0 - q))
        assert chi2_ppf_one_df(q) == pytest.approx(want, rel=1e-10), q


def test_edges() -> None:
    assert f_sf(0.0, 3, 4) == 1.0 and f_sf(np.inf, 3, 4) == 0.0
    assert np.isnan(f_sf(np.nan, 3, 4))
    assert t_ppf(0.5, 7) == 0.0 and np.isinf(t_ppf(1.0, 7))
