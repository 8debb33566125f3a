"""Stage detection on hand-made load-displacement curves (no LIGGGHTS)."""

from __future__ import annotations

import numpy as np
import pytest

from solver.dem.calibration.curves import detect_stages

DISP = np.linspace(0.0, 10e-3, 201)
K = 100.0  # N/m


def softening_then_tear(tear_at: float) -> tuple[np.ndarray, np.ndarray]:
    """Linear to 0.4 N at 4 mm, softening linearly to 0.1 N at ``tear_at``, then nothing;
    the one bond breaks at the tear."""
    load = np.where(DISP <= 4e-3, K * DISP,
                    0.4 - 0.3 * (DISP - 4e-3) / (tear_at - 4e-3))
    load = np.where(tear_at < DISP, 0.0, load)
    broken = (tear_at < DISP).astype(float)
    return load, broken


def test_a_softening_kink_that_tears_is_a_fracture() -> None:
    # the load falls below half its peak well before the tear; the bond that breaks at the
    # tear still makes it a fracture
    load, broken = softening_then_tear(8e-3)
    stages = detect_stages(DISP, load, K, 0.0, 1e-3, broken)
    assert stages.fracture and stages.has_three_stages is False  # linear up to the peak
    assert stages.peak_load == pytest.approx(0.4)
    assert stages.drop_fraction == pytest.approx(1.0)
    assert stages.drop_displacement is not None and stages.drop_displacement < 8e-3


def test_a_load_lost_without_a_break_is_no_fracture() -> None:
    load, _ = softening_then_tear(8e-3)
    stages = detect_stages(DISP, load, K, 0.0, 1e-3, np.zeros_like(DISP))
    assert not stages.fracture and stages.drop_fraction == pytest.approx(1.0)
