"""Load-displacement curve analysis: peak, initial stiffness, the three stages, the drop.

The study describes its bending curves in three stages: initial (linear) bending, nonlinear
deformation up to the peak, and fracture with a sudden load drop. Those are the features a
calibration can match, so they are detected from the curve rather than assumed:

* initial stiffness: least-squares slope of load on displacement over the small-deflection
  window (from a quarter of ``linear_limit`` up to it), with intercept: the first quarter is
  the toe where the straw beds into its supports and indenter (as testing standards leave
  out the toe region), and the intercept absorbs the preload of that bedding;
* end of the linear stage: the first point beyond the window where the load departs from the
  initial line by more than ``tolerance`` (relative), i.e. the curve is no longer linear;
* fracture: after the peak the load falls below ``(1 - drop)`` x peak, and bonds broke
  between the peak and the lowest load after it (a straw slipping off its supports also
  loses its load, but breaks nothing; a softening kink loses much of it before its hinge
  tears).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from solver.errors import SimulationError

LINEARITY_TOLERANCE = 0.05
"""Relative departure from the initial line that ends the linear stage."""
TOE_FRACTION = 0.25
"""Start of the stiffness window as a fraction of its end (the bedding-in toe is left out)."""
FRACTURE_DROP = 0.5
"""A load drop of at least this fraction of the peak counts as fracture."""


@dataclass(frozen=True)
class Stages:
    """Where the curve changes character (displacements in m, loads in N)."""

    linear_end: float | None  # end of the linear stage (None: linear up to the peak)
    peak_displacement: float
    peak_load: float
    fracture: bool  # a load drop of >= FRACTURE_DROP x peak after the peak
    drop_fraction: float  # (peak - lowest load after it) / peak
    drop_displacement: float | None  # where the load first fell below the drop threshold

    @property
    def has_three_stages(self) -> bool:
        """Linear, then nonlinear before the peak, then fracture."""
        return (self.fracture and self.linear_end is not None
                and self.linear_end < self.peak_displacement)

    def as_dict(self) -> dict[str, Any]:
        mm = 1000.0
        return {
            "linear": {"from_mm": 0.0,
                       "to_mm": (self.linear_end if self.linear_end is not None
                                 else self.peak_displacement) * mm},
            "nonlinear": (None if self.linear_end is None else
                          {"from_mm": self.linear_end * mm,
                           "to_mm": self.peak_displacement * mm}),
            "fracture": ({"at_mm": self.peak_displacement * mm,
                          "load_drop_fraction": self.drop_fraction,
                          "drop_complete_at_mm": (None if self.drop_displacement is None
                                                  else self.drop_displacement * mm)}
                         if self.fracture else None),
            "three_stages": self.has_three_stages,
        }


def initial_stiffness(disp: NDArray[np.float64], load: NDArray[np.float64],
                      linear_limit: float) -> tuple[float, float]:
    """(slope N/m, intercept N) of the least-squares line over displacement <= limit."""
    # only the loading branch up to the first exit from the window: after a fracture the
    # fragments fall back through it at no load
    beyond = np.nonzero(disp > linear_limit)[0]
    end = int(beyond[0]) if len(beyond) else len(disp)
    mask = np.zeros(len(disp), dtype=bool)
    mask[:end] = disp[:end] >= TOE_FRACTION * linear_limit
    if int(mask.sum()) < 4:
        raise SimulationError(
            f"only {int(mask.sum())} curve points within the small-deflection window "
            f"({linear_limit * 1000:.3g} mm)", field="curve",
            hint="record the curve more often or load further")
    slope, intercept = np.polyfit(disp[mask], load[mask], 1)
    return float(slope), float(intercept)


def detect_stages(disp: NDArray[np.float64], load: NDArray[np.float64], stiffness: float,
                  intercept: float, linear_limit: float,
                  broken: NDArray[np.float64] | None = None,
                  tolerance: float = LINEARITY_TOLERANCE,
                  drop: float = FRACTURE_DROP) -> Stages:
    """The stages of a load-displacement curve (see the module docstring)."""
    peak = int(np.argmax(load))
    peak_load, peak_disp = float(load[peak]), float(disp[peak])
    # the load chatters (spheres on facets): compare a moving mean over the pre-peak part,
    # and call the curve nonlinear only where it leaves the line for good before the peak
    smooth = _moving_mean(load[: peak + 1], max(3, (peak + 1) // 25))
    line = stiffness * disp[: peak + 1] + intercept
    inside = np.abs(smooth - line) <= tolerance * np.maximum(np.abs(line), 1e-12)
    inside[: int(np.argmax(disp > linear_limit))] = True
    last_inside = int(np.nonzero(inside)[0].max()) if inside.any() else 0
    linear_end = (float(disp[last_inside + 1]) if last_inside + 1 < peak else None)
    after = load[peak:]
    lowest = float(after.min()) if len(after) else peak_load
    drop_fraction = (peak_load - lowest) / peak_load if peak_load > 0 else 0.0
    below = np.nonzero(after < (1.0 - drop) * peak_load)[0]
    drop_disp = float(disp[peak + int(below[0])]) if len(below) else None
    fractured = drop_fraction >= drop
    if fractured and broken is not None:
        end = peak + int(np.argmin(after))
        fractured = bool(broken[end] > broken[max(peak - 1, 0)])
    return Stages(linear_end=linear_end, peak_displacement=peak_disp, peak_load=peak_load,
                  fracture=fractured, drop_fraction=drop_fraction,
                  drop_displacement=drop_disp)


def _moving_mean(values: NDArray[np.float64], width: int) -> NDArray[np.float64]:
    """Centred moving mean; the window shrinks at the ends instead of padding."""
    kernel = np.ones(width)
    total = np.convolve(values, kernel, mode="same")
    count = np.convolve(np.ones_like(values), kernel, mode="same")
    return np.asarray(total / count, dtype=float)


def work_done(disp: NDArray[np.float64], load: NDArray[np.float64]) -> NDArray[np.float64]:
    """Cumulative work of the load, J (trapezoids), one value per point."""
    steps = 0.5 * (load[1:] + load[:-1]) * np.diff(disp)
    return np.concatenate(([0.0], np.cumsum(steps)))
