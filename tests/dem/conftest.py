"""Fixtures of the tests that run our LIGGGHTS build (``binary``, the serial one, is in
tests/conftest.py: the dashboard's LIGGGHTS test needs it too)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from solver.dem.binary import liggghts_binary
from solver.errors import SimulationError


@pytest.fixture(scope="session")
def binaries() -> tuple[Path, Path, str]:
    """The serial and the MPI build with ``mpirun``, for tests that compare the two."""
    mpirun = shutil.which("mpirun")
    if mpirun is None:
        pytest.fail("mpirun is missing: scripts/test.sh installs OpenMPI with the MPI build")
    try:
        return liggghts_binary("serial"), liggghts_binary("mpi"), mpirun
    except SimulationError as err:
        pytest.fail(err.one_line())
