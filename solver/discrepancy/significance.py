"""The significance test shared by detection and by the check that an explanation fits.

With known variances sum(e^2 / var) is chi-square with n degrees of freedom. When the
variances were estimated (replicates: df_m degrees of freedom, combined by
Welch-Satterthwaite), (sum(e^2 / var) / n) is referred to F(n, df) instead, which is the
exact test when one pooled variance scales every residual, and conservative otherwise.
"""

from __future__ import annotations

import math

from scipy import stats


def misfit_p(chi2: float, n: int, df: float) -> float:
    """P(a statistic this large | the residuals are noise), n residual degrees of freedom."""
    if n <= 0:
        return 1.0
    if math.isinf(df):
        return float(stats.chi2.sf(chi2, n))
    return float(stats.f.sf(chi2 / n, n, df))
