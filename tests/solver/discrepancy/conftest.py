"""The synthetic study and helpers to hide effects in measured data."""

from __future__ import annotations

from pathlib import Path

import pytest

from solver.backends.synthetic import SyntheticBackend
from solver.study import Study, load_study

EXAMPLES = Path(__file__).resolve().parents[3] / "examples"
NOISE = {"chopping_rate": 0.5, "throwing_cv": 0.1}


@pytest.fixture(scope="session")
def synthetic_study() -> Study:
    return load_study(EXAMPLES / "synthetic_chopper_study.yaml")


@pytest.fixture(scope="session")
def synthetic(synthetic_study: Study) -> SyntheticBackend:
    return SyntheticBackend.from_study(synthetic_study)


@pytest.fixture(scope="session")
def reference_study() -> Study:
    return load_study(EXAMPLES / "reference_study.yaml")
