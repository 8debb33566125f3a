"""The dashboard end to end in real headless Chromium against a real ``demdoe up``.

``demdoe up`` here is the real one (``dashboard_up`` in conftest.py: the API serving the
built dashboard at /, a simulation worker, an analysis worker and beat, on Redis and a
throwaway SQLite database), shared by both browser runs of this module.

- frontend/e2e/run.mjs drives Debian's chromium through playwright-core: sign in, create a
  surrogate study, watch it complete, read ANOVA, turn a surface, change a goal and see the
  optimum move, choose NSGA-II and read its Pareto front (plotted as the API gives it, a
  point picked by a click), upload measured data, investigate a discrepancy (a synthetic
  study), cancel a study, make a schedule with its cron previewed, create and revoke an API
  key.
- frontend/e2e/liggghts.mjs watches one smoke LIGGGHTS study (2 runs, the fewest the API
  takes on that backend) complete on the worker's real LIGGGHTS build: runs completed with
  their durations and DEM responses, then its analysis.

axe-core on every page and a keyboard walk (frontend/e2e/browser.mjs). Screenshots of every
page go to out/dashboard-e2e/.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.frontend.conftest import Dashboard, run_browser

BROWSER_RUN_S = 720
"""The surrogate run's limit: the discrepancy investigation alone simulates a few hundred
synthetic runs on the two workers (a minute or two, more on a loaded machine)."""
LIGGGHTS_RUN_S = 600
"""The LIGGGHTS run's limit: two smoke runs side by side, some 10-60 s each on a free core,
minutes on the loaded 2-core machine (liggghts.mjs waits up to 540 s for done)."""


@pytest.mark.timeout(BROWSER_RUN_S + 180)
def test_dashboard_end_to_end(dashboard_up: Dashboard, node: str, chromium: str) -> None:
    pages = run_browser("run.mjs", dashboard_up, node, chromium, BROWSER_RUN_S)
    for page in ("signin", "signin-wrong-key", "studies", "new-study", "study-runs", "analysis",
                 "surfaces", "optimum", "optimum-moved", "optimum-pareto", "optimum-confirmation",
                 "measurements", "measurements-refused", "discrepancy", "schedules", "keys",
                 "connection-lost"):
        assert page in pages, f"no screenshot of {page}: {sorted(pages)}"


@pytest.mark.liggghts
@pytest.mark.timeout(LIGGGHTS_RUN_S + 60)
def test_a_liggghts_study_completes_in_the_browser(
    dashboard_up: Dashboard, node: str, chromium: str, binary: Path
) -> None:
    # ``binary``: a missing build fails here with setup's hint, not after the study's timeout
    pages = run_browser("liggghts.mjs", dashboard_up, node, chromium, LIGGGHTS_RUN_S)
    for page in ("study-liggghts", "analysis-liggghts"):
        assert page in pages, f"no screenshot of {page}: {sorted(pages)}"
