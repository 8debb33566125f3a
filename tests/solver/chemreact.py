"""Myers, Montgomery & Anderson-Cook, Response Surface Methodology (3rd ed., 2009), Table 7.6:
a chemical-process CCD in two blocks (block B1: the 2^2 factorial with 3 centre points, run
first; block B2: the four axial points at +/-1.414 with 3 more centre points), yield against
time (85 +/- 5 min) and temperature (175 +/- 5 F). The same data are R's rsm::ChemReact,
with the block labels ``B1`` and ``B2``.

Reference numbers: the book's analysis as rsm prints it (Lenth, rsm vignette "article-JSS"),
with more digits from R's own least squares (r-base-core 4.2):

    d$x1 <- (d$Time - 85) / 5; d$x2 <- (d$Temp - 175) / 5
    options(contrasts = c("contr.sum", "contr.poly"))
    m <- lm(Yield ~ Block + x1 + x2 + I(x1*x2) + I(x1^2) + I(x2^2), data = d)
    coef(m); anova(m); summary(m)$r.squared
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

TIME = [80, 80, 90, 90, 85, 85, 85, 85, 85, 85, 92.07, 77.93, 85, 85]
TEMP = [170, 180, 170, 180, 175, 175, 175, 175, 175, 175, 175, 175, 182.07, 167.93]
BLOCK = ["B1"] * 7 + ["B2"] * 7
YIELD = [80.5, 81.5, 82.0, 83.5, 83.9, 84.3, 84.0, 79.7, 79.8, 79.5, 78.4, 75.6, 78.5, 77.0]

# R, effect (sum-to-zero) coding as Design-Expert uses; block B1's effect is +Block1
COEF = {"Intercept": 81.866662322513676, "A": 0.932540813662859, "B": 0.577712234547409,
        "AB": 0.125000000000015, "A^2": -1.308555445124639, "B^2": -0.933442160912806}
BLOCK_EFFECT_B1 = 2.228764880936298
SS_BLOCK = 69.5314285714283
SS_RESIDUAL = 0.186404553354278
R2_AFTER_BLOCKS = 0.993262254087163  # (SS_total - SS_block - SSE) / (SS_total - SS_block)
R2_BLOCKS_IN_MODEL = 0.998082201308857  # R's summary(m)$r.squared
R2_UNBLOCKED = 0.282593079264511  # the same model with the block column ignored
STATIONARY = (0.372295397461474, 0.334380203385955)
EIGENVALUES = (-1.318694893010527, -0.923302713026917)
LOF_DF, PURE_ERROR_DF = 3, 4


def study_doc(**design: Any) -> dict[str, Any]:
    return {
        "name": "mma-table-7-6",
        "factors": [{"name": "time", "low": 80, "high": 90, "unit": "min"},
                    {"name": "temperature", "low": 170, "high": 180, "unit": "F"}],
        "design": {"type": "central_composite", "center_points": 6, "axial_center_points": 3,
                   "blocks": 2, **design},
        "responses": [{"name": "yield_pct", "unit": "%"}],
        "model": {"order": "quadratic"},
    }


def write_table(path: Path, *, block_header: str | None = "Block",
                blocks: list[str] | None = None, rows: slice = slice(None)) -> Path:
    """The table as a user would write it (``Block`` capitalised, text labels)."""
    header = ["Run", "time", "temperature"]
    if block_header is not None:
        header.append(block_header)
    header.append("yield_pct")
    labels = blocks if blocks is not None else BLOCK
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for i in range(len(TIME))[rows]:
            row: list[object] = [i + 1, TIME[i], TEMP[i]]
            if block_header is not None:
                row.append(labels[i])
            row.append(YIELD[i])
            w.writerow(row)
    return path
