"""Straw the machine is done with leaves the run (fidelity ``discharged_straw: removed``).

Why: each sphere in the run costs about 0.4 us a step wherever it lies, and over a point
the run holds about half its straw, most of it thrown and lying behind the machine
(docs/device-record.md, "A study point's cost"). The responses must be read as before:
what is deleted must have been recorded first, and a bond the deletion cuts is no break.
"""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from solver.dem.model.deck import BREAKS_FILE, REMOVAL_REGION, removal_bounds, removal_steps
from solver.dem.model.plan import RunPlan, plan_run
from solver.dem.model.prepare import PreparedRun, prepare_run
from solver.dem.model.spec import parse_spec
from solver.dem.post.analyse import PARTNER_REMOVED, analyse
from solver.dem.post.discharge import track
from solver.dem.post.fragments import Fragment
from solver.dem.post.readers import Frame, read_breaks
from solver.dem.post.zones import Reach, unchopped_places
from solver.dem.runner import run_liggghts
from solver.errors import SimulationError

SPEC: dict[str, Any] = {"rotor_speed_rpm": 2000, "forward_speed_m_s": 1.0,
                        "clearance_cm": 10.0, "fidelity": "smoke", "seed": 5, "dumps": "none"}


def _removed(plan: RunPlan) -> RunPlan:
    return replace(plan, fidelity=plan.fidelity.model_copy(update={
        "discharged_straw": "removed", "feed_insertion": "staged"}))


def _prep(tmp_path: Path) -> PreparedRun:
    spec = parse_spec(SPEC)
    return prepare_run(spec, tmp_path / "removed", plan=_removed(plan_run(spec)))


def test_kept_straw_is_the_default_and_writes_no_deletion(tmp_path: Path) -> None:
    spec = parse_spec(SPEC)
    plan = plan_run(spec)
    assert plan.fidelity.discharged_straw == "kept"
    assert removal_steps(plan) == []
    deck = prepare_run(spec, tmp_path / "kept").deck.read_text()
    assert "delete_atoms" not in deck and f"region {REMOVAL_REGION}" not in deck


def test_deletions_follow_a_dump_and_take_only_landed_straw_behind_the_machine(
        tmp_path: Path) -> None:
    prep = _prep(tmp_path)
    plan = prep.plan
    dump_every = plan.steps_for(plan.fidelity.dump_interval_s)
    deck = prep.deck.read_text().splitlines()
    done, deleted_at = 0, []
    for line in deck:
        if line.startswith("run "):
            done += int(line.split()[1])
        elif line.startswith("delete_atoms"):
            assert line == f"delete_atoms region {REMOVAL_REGION}"
            deleted_at.append(done)
    # every deletion comes after the run that ended on a dump step: that frame has it
    assert deleted_at == removal_steps(plan) and len(deleted_at) > 5
    assert all(s % dump_every == 0 and 0 < s < plan.steps for s in deleted_at)
    assert done == plan.steps  # the release loop still runs the whole time
    outlet = prep.geometry.outlet.plane_x_m
    x, z = removal_bounds(plan, outlet)
    # a piece with a sphere there lies wholly behind the outlet plane, and has landed
    assert x <= outlet - plan.chain.length
    assert z == plan.geometry.landing_layer_m
    region = next(ln for ln in deck if ln.startswith(f"region {REMOVAL_REGION} "))
    bounds = [float(v) for v in re.findall(r"-?\d+\.?\d*(?:e-?\d+)?", region)]
    assert bounds == pytest.approx([x, z], rel=1e-6)


def _frame(step: int, ids: list[int], x: list[float]) -> Frame:
    n = len(ids)
    pos = np.zeros((n, 3))
    pos[:, 0] = x
    return Frame(step=step, ids=np.array(ids, dtype=np.int64),
                 mol=np.array([(i - 1) // 3 + 1 for i in ids], dtype=np.int64), pos=pos,
                 vel=np.zeros((n, 3)))


def test_a_piece_taken_out_behind_the_machine_stays_discharged_and_thrown() -> None:
    # straw 1 (3 spheres) in two pieces: [0] is thrown and then deleted, [1, 2] stays inside
    frags = [Fragment(straw=1, first=0, spheres=1, length_m=0.01, mass_kg=1.0),
             Fragment(straw=1, first=1, spheres=2, length_m=0.2, mass_kg=2.0)]
    frames = [_frame(0, [1, 2, 3], [0.5, 0.5, 0.5]), _frame(1, [1, 2, 3], [0.0, 0.1, 0.1]),
              _frame(2, [1, 2, 3], [-1.0, 0.1, 0.1]), _frame(3, [2, 3], [0.1, 0.1])]
    disc = track(frames, frags, 3, 1.0, lip_x=0.4, outlet_x=-0.5, width=None, excluded=set())
    assert disc.exit_time_s == [2.0, None]
    assert disc.discharged_kg.tolist() == [0.0, 0.0, 1.0, 1.0]  # not lost at frame 3
    reach = Reach(axis_z_m=0.3, pin_radius_m=0.1, tip_radius_m=0.25, ground_reach_z_m=0.05,
                  outlet_x_m=-0.5, lip_x_m=0.4)
    places = unchopped_places(frames[-1], [(frags[0].atom_ids(3), 1.0)], reach)
    assert places is not None and places["thrown"] == 100.0


@pytest.mark.liggghts
def test_straw_deleted_before_a_dump_saw_it_leave_is_refused(binary: Path,
                                                             tmp_path: Path) -> None:
    """LIGGGHTS deletes bonded straw in the middle of a run (the bond style breaks a bond
    whose partner is gone, as partner_missing); post-processing refuses a deletion the
    dumps did not see leave the machine: here the test moves the region onto the chamber
    floor, where rooted stems stand until the blades reach them."""
    prep = _prep(tmp_path)
    deck = prep.deck.read_text()
    lip = float(prep.geometry.summary["front_lip_x_m"])
    z = prep.plan.geometry.landing_layer_m
    floor = f"region {REMOVAL_REGION} block INF {lip:.6g} INF INF INF {z:.6g} units box"
    deck = re.sub(rf"^region {REMOVAL_REGION} .*$", floor, deck, flags=re.MULTILINE)
    prep.deck.write_text(deck)
    outcome = run_liggghts(prep.deck, prep.run_dir, timeout_s=600, binary=binary)
    log = outcome.log_path.read_text()
    deleted = [int(n) for n in re.findall(r"^Deleted (\d+) atoms", log, re.MULTILINE)]
    assert sum(deleted) > 0
    modes = {b.mode for b in read_breaks(prep.run_dir / BREAKS_FILE)}
    assert PARTNER_REMOVED in modes  # bonds to deleted spheres: events, not faults
    with pytest.raises(SimulationError, match="before a dump saw it leave"):
        analyse(prep)
