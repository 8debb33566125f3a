"""The bench sweep's trend verdict: a slope counts as a rise only beyond twice its error."""

from __future__ import annotations

import json
from pathlib import Path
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
    assert r1["residual_sd"] == pytest.approx(np.sqrt(resid @ resid / (len(x) - 2)))
    assert "counting_se_rms" not in r1  # the rows carry no counting errors
    assert r1["means"]["1800.0"] == pytest.approx(y[x == 1800].mean())
    assert not out["torque_mean_nm vs A"]["rises"]
    assert "power_mean_w vs A" not in out  # no values
    assert out["chopping_rate_pct vs B"]["runs"] == 5  # 4 replicates at 1.0 and one at 0.8


def test_seed_as_block_removes_the_feed_scatter() -> None:
    """Seeds that differ by a lot (their feed) but rise alike within themselves: the pooled
    slope drowns in the seed-to-seed scatter, the blocked one does not; its slope and error
    agree with a least-squares fit with one intercept per seed done here by numpy."""
    rng = np.random.default_rng(11)
    rows, offsets = [], rng.normal(0, 4, 6)
    for seed, off in enumerate(offsets):
        for a in (1800, 2000, 2200):
            rows.append(_row(a, 1.0, 88 + off + 0.005 * (a - 1800) + rng.normal(0, 0.3),
                             0.15, seed))
    r1 = trends(rows)["chopping_rate_pct vs A"]
    x = np.array([r["spec"]["rotor_speed_rpm"] for r in rows], dtype=float)
    y = np.array([r["chopping_rate_pct"] for r in rows])
    seeds = np.array([r["spec"]["seed"] for r in rows])
    design = np.column_stack([x] + [(seeds == s).astype(float) for s in range(6)])
    coef, res, *_ = np.linalg.lstsq(design, y, rcond=None)
    sigma2 = float(res[0]) / (len(y) - design.shape[1])
    se = np.sqrt(sigma2 * np.linalg.inv(design.T @ design)[0, 0])
    assert r1["slope_blocked"] == pytest.approx(coef[0])
    assert r1["slope_blocked_se"] == pytest.approx(se)
    assert r1["slope"] < 2 * r1["slope_se"]  # pooled: not beyond the feed scatter
    assert r1["rises"]  # blocked: it is


def test_counting_error_of_r1_is_reported_beside_its_scatter() -> None:
    rows = [_row(a, 1.0, 90.0 + 0.01 * (a - 1800) + d, 0.1, 1) | {
        "chopping_rate_counting_se_pct": se}
        for a, d, se in ((1800, 0.5, 3.0), (2000, -1.0, 4.0), (2200, 0.5, None))]
    r1 = trends(rows)["chopping_rate_pct vs A"]
    assert r1["counting_se_rms"] == pytest.approx(np.sqrt((9.0 + 16.0) / 2))
    assert "counting_se_rms" not in trends(rows)["torque_mean_nm vs A"]


def test_r1_through_strikes_matches_a_least_squares_fit() -> None:
    # R1 made of strikes alone (4 points per strike) plus scatter; strikes rise with A
    rng = np.random.default_rng(5)
    rows = []
    for seed in range(5):
        for a in (1800, 2000, 2200):
            k = 6.0 + 0.002 * (a - 1800) + rng.normal(0, 0.3)
            rows.append(_row(a, 1.0, 60 + 4 * k + rng.normal(0, 1), 0.1, seed)
                        | {"strikes_per_straw": k})
    got = trends(rows)["chopping_rate_pct vs strikes_per_straw"]
    k = np.array([r["strikes_per_straw"] for r in rows])
    a = np.array([r["spec"]["rotor_speed_rpm"] for r in rows], dtype=float)
    y = np.array([r["chopping_rate_pct"] for r in rows])
    coef = np.linalg.lstsq(np.column_stack([np.ones_like(k), k]), y, rcond=None)[0]
    both = np.linalg.lstsq(np.column_stack([np.ones_like(k), k, a]), y, rcond=None)[0]
    assert got["runs"] == 15
    assert got["per_strike"] == pytest.approx(coef[1])
    assert got["a_given_strikes"] == pytest.approx(both[2], abs=1e-9)
    assert got["p_value"] < 1e-3 and got["a_given_strikes_p"] > 0.01
    assert "chopping_rate_pct vs strikes_per_straw" not in trends(rows[:4])


def test_blocked_slope_needs_two_seeds_with_two_levels() -> None:
    rows = [_row(1800, 1.0, 90.0, 0.1, 1), _row(2000, 1.0, 91.0, 0.1, 1),
            _row(2200, 1.0, 92.5, 0.1, 2)]
    r1 = trends(rows)["chopping_rate_pct vs A"]
    assert "slope_blocked" not in r1 and r1["rises"] == (r1["slope"] > 2 * r1["slope_se"])


def test_collect_reads_the_finished_runs_of_a_stopped_sweep(tmp_path: Path) -> None:
    from bench.dem import KEYS, collect

    def run_dir(name: str, status: str, r1: float, params: dict[str, float]) -> None:
        d = tmp_path / name
        d.mkdir()
        responses = {k: 1.0 for k in KEYS} | {"chopping_rate_pct": r1}
        d.joinpath("result.json").write_text(json.dumps({
            "status": status, "responses": responses,
            "timings": {"prepare_s": 0.5, "liggghts_s": 3.0, "post_s": 1.0,
                        "particle_steps_per_s": 1e6},
            "spec": {"rotor_speed_rpm": 1800.0, "forward_speed_m_s": 1.0, "clearance_cm": 10.0,
                     "seed": 2, "params": params}}))

    run_dir("study-1800-1.0-10.0-s2", "completed", 88.5, {})
    run_dir("weakened-1800-1.0-10.0-s2", "completed", 95.0, {"bond_normal_strength": 1e6})
    run_dir("study-2000-1.0-10.0-s2", "failed", 0.0, {})
    (tmp_path / "study-2200-1.0-10.0-s2").mkdir()  # still running: no result.json yet
    rows = collect(tmp_path)
    assert [(r["variant"], r["chopping_rate_pct"]) for r in rows] == [("study", 88.5),
                                                                       ("weakened", 95.0)]
    assert rows[0]["wall_s"] == 4.5
    assert rows[0]["spec"] == {"rotor_speed_rpm": 1800.0, "forward_speed_m_s": 1.0,
                               "clearance_cm": 10.0, "seed": 2}


def test_each_trend_holds_the_other_factors_at_the_centre() -> None:
    """Clearance runs at 2000 rpm and 1.0 m/s join neither the rotor-speed nor the
    forward-speed slope, and the clearance slope takes only them and the centre runs."""
    rows = [_row(a, 1.0, 80 + 0.01 * (a - 1800) + s, 0.15, s) for s in range(3)
            for a in (1800, 2000, 2200)]
    for s in range(3):
        for c, r1 in ((8.0, 70.0), (12.0, 99.0)):
            row = _row(2000, 1.0, r1 + s, 0.15, s)
            row["spec"]["clearance_cm"] = c
            rows.append(row)
    out = trends(rows)
    assert out["chopping_rate_pct vs A"]["runs"] == 9
    assert out["chopping_rate_pct vs A"]["slope"] == pytest.approx(0.01)
    c = out["chopping_rate_pct vs C"]
    assert c["runs"] == 9 and set(c["means"]) == {"8.0", "10.0", "12.0"}
    # the centre run of seed s has R1 80 + 2 + s: levels 70 / 82 / 99 plus the seed's offset
    x = np.array([v for _ in range(3) for v in (8.0, 10.0, 12.0)])
    y = np.array([v + s for s in range(3) for v in (70.0, 82.0, 99.0)])
    assert c["slope"] == pytest.approx(np.polyfit(x, y, 1)[0])
    assert c["slope_blocked"] == pytest.approx(np.polyfit(x, y, 1)[0])  # equal offsets
    assert "chopping_rate_pct vs B" not in out  # one forward speed only
