"""Study documents and small waits shared by the service tests."""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from store.rundirs import files_dir, run_dir

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"

# A quadratic surrogate in coded units for the reference chopper study (three factors).
MODELS: dict[str, dict[str, float]] = {
    "chopping_rate": {
        "Intercept": 96.6,
        "A": 1.5,
        "B": -1.8,
        "C": -0.9,
        "AB": 0.4,
        "AC": 0.2,
        "BC": -0.3,
        "A^2": -3.1,
        "B^2": -2.0,
        "C^2": -1.2,
    },
    "throwing_cv": {
        "Intercept": 10.4,
        "A": -0.2,
        "B": 0.3,
        "C": 0.25,
        "AB": 0.05,
        "AC": -0.04,
        "BC": 0.02,
        "A^2": 0.1,
        "B^2": -0.2,
        "C^2": 0.15,
    },
}

def reference_document() -> dict[str, Any]:
    doc: dict[str, Any] = yaml.safe_load((EXAMPLES / "reference_study.yaml").read_text())
    return doc


def surrogate_document(**simulation: Any) -> dict[str, Any]:
    """The reference study with a surrogate simulation block (overrides by keyword)."""
    doc = reference_document()
    sim: dict[str, Any] = {
        "backend": "surrogate",
        "models": copy.deepcopy(MODELS),
        "noise_sd": {"chopping_rate": 0.3, "throwing_cv": 0.05},
        "seed": 7,
        "cost_s": 0.05,
    }
    sim.update(simulation)
    doc["simulation"] = sim
    return doc


def two_run_document(**simulation: Any) -> dict[str, Any]:
    """A study of two runs (one factor, two levels, a linear model): short enough that a
    worker of two or three processes holds both at once, or leaves one process idle."""
    doc = surrogate_document(models={
        "chopping_rate": {"Intercept": 96.0, "A": 1.5},
        "throwing_cv": {"Intercept": 10.0, "A": -0.2}}, **simulation)
    doc["factors"] = doc["factors"][:1]
    doc["design"] = {"type": "full_factorial", "levels": 2, "seed": 3}
    doc["model"] = {"order": "linear"}
    return doc


def current_dir(root: Path, study_id: int, run_no: int) -> Path:
    """The directory of the run's latest attempt (its run directory before one started)."""
    return files_dir(root, study_id, run_no) or run_dir(root, study_id, run_no)


def wait_for(check: Callable[[], Any], timeout: float, what: str, step: float = 0.1) -> Any:
    """Poll ``check`` until it returns something truthy; fail with ``what`` on timeout."""
    end = time.monotonic() + timeout
    last: Any = None
    while time.monotonic() < end:
        last = check()
        if last:
            return last
        time.sleep(step)
    raise AssertionError(f"timed out after {timeout:g} s waiting for {what} (last: {last!r})")
