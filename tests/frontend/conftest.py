"""The dashboard's checks need its npm packages and its build (bash scripts/frontend.sh)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
FRONTEND = ROOT / "frontend"


@pytest.fixture(scope="session")
def node() -> str:
    path = shutil.which("node")
    if path is None or not (FRONTEND / "node_modules").is_dir():
        pytest.fail("Node.js and the dashboard's packages are needed: bash scripts/frontend.sh")
    return path
