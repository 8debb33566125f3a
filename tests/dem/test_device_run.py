"""Real LIGGGHTS runs of the chopper at smoke fidelity (each ~10-30 s on a shared core).

The straw is the default one, the study's as EDEM ran it (docs/straw-model.md section 3).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from solver.cli.dem_commands import register
from solver.dem.model.spec import parse_spec
from solver.dem.post.fragments import broken_links, fragments
from solver.dem.post.readers import read_breaks
from solver.dem.simulate import RunResult, simulate

pytestmark = pytest.mark.liggghts

BASE: dict[str, Any] = {"rotor_speed_rpm": 2000, "forward_speed_m_s": 0.87,
                        "clearance_cm": 10.5, "dumps": "keep"}


@pytest.fixture(scope="module")
def base_run(tmp_path_factory: pytest.TempPathFactory) -> RunResult:
    return simulate(parse_spec(BASE), tmp_path_factory.mktemp("base"))


def test_smoke_run_chops_some_straw_but_not_all(base_run: RunResult) -> None:
    r = base_run.responses
    assert base_run.status == "completed"
    assert 0 < r["bonds_broken"] < r["bonds_total"]
    assert r["straws_entered"] >= 1 and r["straw_mass_in_kg"] > 0
    assert r["torque_peak_nm"] > 0 and r["power_peak_w"] > 0


def test_chopping_rate_follows_from_the_break_events(base_run: RunResult) -> None:
    # recompute R1 from the raw events file and fragments.csv, independently of responses
    run = base_run.run_dir
    plan = base_run.document["plan"]["chain"]
    n = plan["spheres_per_straw"]
    straws = base_run.responses["straws_released"]
    breaks = read_breaks(run / "bond_breaks.txt")
    assert len(breaks) == base_run.responses["bonds_broken"]
    frags = fragments(straws, n, plan["spacing_m"], plan["sphere_mass_kg"],
                      broken_links(((b.tag1, b.tag2) for b in breaks), n, straws))
    rows = (run / "fragments.csv").read_text().splitlines()[1:]
    assert len(rows) == len(frags)
    entered = [f for f, row in zip(frags, rows, strict=True) if row.split(",")[5] != ""]
    stubble = [f for f in entered if f.first == 0 and f.length_m <= 0.05 + 2 * plan["spacing_m"]]
    counted = [f for f in entered if f not in stubble]
    chopped = sum(f.mass_kg for f in counted if f.length_m <= 0.1)
    total = sum(f.mass_kg for f in counted)
    r = base_run.responses
    # a smoke run ends before any field it fed has passed the machine: R1 is on what entered
    assert r["straws_sampled"] == 0 and r["chopping_rate_basis"] == "entered"
    assert r["chopping_rate_pct"] == pytest.approx(100 * chopped / total)
    assert r["chopping_rate_entered_pct"] == r["chopping_rate_pct"]
    assert r["chopping_rate_sampled_pct"] is None
    # R1's shortfall, by where its long pieces ended: all of it placed somewhere
    places = r["unchopped_place_pct"]
    if r["chopping_rate_pct"] < 100.0:
        assert set(places) == {"under_rotor", "thrown", "in_chamber", "ahead"}
        assert sum(places.values()) == pytest.approx(100.0)
    else:
        assert places is None


def test_power_is_torque_times_omega(base_run: RunResult) -> None:
    omega = 2000 * 2 * 3.141592653589793 / 60
    r = base_run.responses
    assert r["power_peak_w"] == pytest.approx(r["torque_peak_nm"] * omega, rel=1e-5)


def test_run_directory_holds_result_csvs_and_plots(base_run: RunResult) -> None:
    run = base_run.run_dir
    doc = json.loads((run / "result.json").read_text())
    assert doc["status"] == "completed" and doc["key"] == parse_spec(BASE).key()
    assert doc["physics"]["enabled"] == ["wet_adhesion"]
    for name in ("torque.csv", "energy.csv", "chamber.csv", "fragments.csv",
                 "plots/torque_power.png", "dump/straw.dump", "final.dump"):
        assert (run / name).is_file(), name


def test_air_drag_slows_the_thrown_straw(base_run: RunResult, tmp_path: Path) -> None:
    drag = simulate(parse_spec({**BASE, "dumps": "none",
                                "physics": {"air_drag": {"enabled": True,
                                                         "drag_coefficient": 3.0}}}), tmp_path)
    assert drag.responses["straw_kinetic_energy_peak_j"] < \
        base_run.responses["straw_kinetic_energy_peak_j"]
    assert not (tmp_path / "dump" / "straw.dump").exists()  # policy none prunes dumps


def test_cli_simulate_prints_the_contract(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                          ) -> None:
    import argparse

    spec_file = tmp_path / "extra.json"
    spec_file.write_text(json.dumps({"simulated_time_s": 0.25}))
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["simulate", "--rotor-speed", "2000", "--forward-speed", "0.87",
                              "--clearance", "10.5", "--fidelity", "smoke", "--spec",
                              str(spec_file), "--out", str(tmp_path / "run"), "--json"])
    assert args.handler(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"chopping_rate_pct", "throwing_cv_pct", "torque_mean_nm",
                        "torque_peak_nm", "power_mean_w", "power_peak_w", "bonds_broken",
                        "straw_mass_in_kg", "fragment_lengths_mm", "status"}
    assert out["status"] == "completed"
