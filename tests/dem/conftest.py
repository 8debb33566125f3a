"""Fixtures of the tests that run our LIGGGHTS build."""

from __future__ import annotations

import shutil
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
