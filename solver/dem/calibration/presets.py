"""Fidelity presets of the virtual calibration tests.

The sphere size of each preset is the device model's (``solver.dem.model.fidelity``), so a
straw calibrated at ``smoke`` is the straw the ``smoke`` chopper runs use. What the device
presets do not say is how fast a quasi-static test may be driven: that is the one thing set
here, as the loading time in periods of the specimen's slowest relevant vibration mode. The
study's 10 mm/min is only affordable at ``study`` fidelity (a cluster job); the faster rates of
``smoke`` and ``bench`` are shown quasi-static by every run (kinetic energy / work, reported).
"""

from __future__ import annotations

from dataclasses import dataclass

from solver.dem.model.fidelity import PRESETS as DEVICE_PRESETS
from solver.errors import InputError

STUDY_RATE_M_S = 10.0e-3 / 60.0
"""The study's loading rate, 10 mm/min."""


@dataclass(frozen=True)
class CalibrationFidelity:
    """What one calibration-test fidelity fixes."""

    name: str
    sphere_radius_m: float  # nominal geometric radius (the device preset's)
    loading_periods: float  # loading time >= this many periods of the first mode
    use_study_rate: bool  # drive at 10 mm/min however slow that is
    heap_pieces: int  # straw pieces poured per heap in the repose test
    repose_heaps: int  # heaps poured side by side in one repose run (the angle is their mean)
    curve_points: int  # rows written to the load-displacement curve (approximately)


def _device_radius(name: str) -> float:
    return DEVICE_PRESETS[name].sphere_radius_mm / 1000.0


PRESETS: dict[str, CalibrationFidelity] = {
    "smoke": CalibrationFidelity("smoke", _device_radius("smoke"), loading_periods=25.0,
                          use_study_rate=False, heap_pieces=90, repose_heaps=8,
                          curve_points=400),
    "bench": CalibrationFidelity("bench", _device_radius("bench"), loading_periods=60.0,
                          use_study_rate=False, heap_pieces=300, repose_heaps=8,
                          curve_points=1000),
    "study": CalibrationFidelity("study", _device_radius("study"), loading_periods=60.0,
                          use_study_rate=True, heap_pieces=2000, repose_heaps=4,
                          curve_points=2000),
}


def fidelity_preset(name: str) -> CalibrationFidelity:
    """The preset called ``name``; an unknown name is an InputError listing the known ones."""
    try:
        return PRESETS[name]
    except KeyError:
        raise InputError(f"no fidelity preset {name!r}", field="fidelity",
                         hint=f"one of {', '.join(PRESETS)}") from None
