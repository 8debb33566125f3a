"""Virtual calibration tests of the straw (three-point bending, cutting, angle of repose) and
the calibration of bond stiffness, bond strengths and surface energy against them.

See docs/calibration.md. Public entry points: :func:`run_test`, :func:`calibrate`.
"""

from __future__ import annotations

from pathlib import Path

from solver.dem.calibration.bending import run_bending
from solver.dem.calibration.fit import Calibration, calibrate, write_parameters
from solver.dem.calibration.presets import PRESETS, CalibrationFidelity, fidelity_preset
from solver.dem.calibration.repose import run_repose
from solver.dem.calibration.results import VirtualTestResult
from solver.dem.calibration.shear import run_shear
from solver.dem.calibration.targets import Targets, load_targets
from solver.dem.materials import DemParameters
from solver.errors import InputError

TESTS = ("bending", "shear", "repose")


def run_test(test: str, params: DemParameters, fidelity: str, workdir: Path, *,
             time_step: float | None = None, timeout_s: float = 600.0,
             supports: str = "rollers") -> VirtualTestResult:
    """Run one virtual test by name in ``workdir`` (``supports``: bending only, "rollers"
    or "pinned", see solver/dem/calibration/bending.py)."""
    fid = fidelity_preset(fidelity)
    if test == "bending":
        return run_bending(params, fid, workdir, time_step=time_step, timeout_s=timeout_s,
                           supports=supports)
    if test == "shear":
        return run_shear(params, fid, workdir, time_step=time_step, timeout_s=timeout_s)
    if test == "repose":
        return run_repose(params, fid, workdir, time_step=time_step, timeout_s=timeout_s)
    raise InputError(f"no virtual test {test!r}", field="test", hint=f"one of {TESTS}")


__all__ = [
    "PRESETS",
    "TESTS",
    "Calibration",
    "CalibrationFidelity",
    "Targets",
    "VirtualTestResult",
    "calibrate",
    "fidelity_preset",
    "load_targets",
    "run_test",
    "write_parameters",
]
