"""The bench sweep's trend verdict: a slope counts as a rise only beyond twice its error."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from bench.dem import trends


def _row(a: float, b: float, r1: float, torque: float, seed: int) -> dict[str, Any]:
    return {"status": "completed", "variant": "study", "chopping_rate_pct": r1,
            "torque_mean_nm": torque, "power_mean_w": None, "bonds_broken": 100 + seed,
            "spec": {"rotor_speed_rpm": a, "forward_speed_m_s": b, "clearance_cm": 10.0,
                     "seed": seed}}


def test_trend_slope_error_and_verdict() -> None:
    rng = np.random.default_rng(3)
    rows = []
    for seed in range(4):
        for a in (1800, 2000, 2200):
            # R1 rises 2 % per 100 rpm with 1 % scatter; torque is pure scatter
            rows.append(_row(a, 1.0, 80 + 0.02 * (a - 1800) + rng.normal(0, 1),
                             0.15 + rng.normal(0, 0.02), seed))
    rows.append(_row(2000, 0.8, 85.0, 0.1, 0))
    rows.append({"status": "failed", "variant": "study",
                 "spec": {"rotor_speed_rpm": 2400, "forward_speed_m_s": 1.0}})
    out = trends(rows)
    r1 = out["chopping_rate_pct vs A"]
    x = np.array([r["spec"]["rotor_speed_rpm"] for r in rows[:12]], dtype=float)
    y = np.array([r["chopping_rate_pct"] for r in rows[:12]])
    slope, intercept = np.polyfit(x, y, 1)
    resid = y - (slope * x + intercept)
    se = np.sqrt(resid @ resid / (len(x) - 2) / ((x - x.mean()) @ (x - x.mean())))
    assert r1["slope"] == pytest.approx(slope) and r1["slope_se"] == pytest.approx(se)
    assert r1["runs"] == 12 and r1["rises"]
    assert r1["means"]["1800.0"] == pytest.approx(y[x == 1800].mean())
    assert not out["torque_mean_nm vs A"]["rises"]
    assert "power_mean_w vs A" not in out  # no values
    assert out["chopping_rate_pct vs B"]["runs"] == 5  # 4 replicates at 1.0 and one at 0.8
