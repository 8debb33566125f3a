"""Fixtures of the tests that run our LIGGGHTS build."""

from __future__ import annotations

from pathlib import Path

import pytest

from solver.dem.binary import liggghts_binary
from solver.errors import SimulationError


@pytest.fixture(scope="session")
def binary() -> Path:
    """Our LIGGGHTS binary; a missing build fails the test with setup's hint."""
    try:
        return liggghts_binary()
    except SimulationError as err:
        pytest.fail(err.one_line())
