"""Shared fixtures: paths to the reference study and its published data; our LIGGGHTS build."""

from __future__ import annotations

from pathlib import Path

import pytest

from solver.dem.binary import liggghts_binary
from solver.errors import SimulationError

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


@pytest.fixture(scope="session")
def reference_study_path() -> Path:
    return EXAMPLES / "reference_study.yaml"


@pytest.fixture(scope="session")
def reference_results_path() -> Path:
    return EXAMPLES / "reference_bbd_results.csv"


@pytest.fixture(scope="session")
def binary() -> Path:
    """Our LIGGGHTS binary; a missing build fails the test with setup's hint."""
    try:
        return liggghts_binary()
    except SimulationError as err:
        pytest.fail(err.one_line())
