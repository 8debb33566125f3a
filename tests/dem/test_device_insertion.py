"""Staged insertion: straw is read into the run when it is due, the same field as parked.

Why it matters: a parked sphere is binned, neighboured, bonded and wall-checked every step
while it waits (86 % of a study step, docs/device-record.md "Parked straw"). Staged, each
release batch is its own data file, read in with ``read_data add`` (our patch 0006 lets an
added file carry bonds) at the batch's step, at the pose the parked deck moves it to.
"""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from solver.dem.model.deck import DATA_FILE
from solver.dem.model.plan import RunPlan, plan_run
from solver.dem.model.prepare import PreparedRun, prepare_run
from solver.dem.model.spec import parse_spec
from solver.dem.post.analyse import analyse
from solver.dem.runner import run_liggghts

SPEC: dict[str, Any] = {"rotor_speed_rpm": 2000, "forward_speed_m_s": 1.0,
                        "clearance_cm": 10.0, "fidelity": "smoke", "seed": 5, "dumps": "none"}
_LOOP = re.compile(r"^Loop time of \S+ on \d+ procs for (\d+) steps with (\d+) atoms",
                   re.MULTILINE)


def _as(plan: RunPlan, insertion: str) -> RunPlan:
    return replace(plan, fidelity=plan.fidelity.model_copy(update={"feed_insertion":
                                                                    insertion}))


def _atoms(path: Path) -> dict[int, tuple[float, float, float]]:
    """id -> centre of every atom in a data file's Atoms section."""
    lines = path.read_text().splitlines()
    start = lines.index("Atoms") + 2
    end = lines.index("Bonds") if "Bonds" in lines else len(lines)
    out = {}
    for ln in lines[start:end]:
        if ln.strip():
            f = ln.split()
            out[int(f[0])] = (float(f[2]), float(f[3]), float(f[4]))
    return out


def _pair(tmp_path: Path) -> tuple[PreparedRun, PreparedRun]:
    spec = parse_spec(SPEC)
    plan = plan_run(spec)
    assert plan.fidelity.feed_insertion == "parked"  # the default until R2 is understood
    staged = prepare_run(spec, tmp_path / "staged", plan=_as(plan, "staged"))
    parked = prepare_run(spec, tmp_path / "parked", plan=_as(plan, "parked"), feed=staged.feed)
    return staged, parked


def test_staged_batches_are_the_parked_field_at_its_release_poses(tmp_path: Path) -> None:
    staged, parked = _pair(tmp_path)
    field = _atoms(parked.run_dir / DATA_FILE)
    deck = staged.deck.read_text()
    assert staged.feed.batches[0].step == 0 and "displace_atoms" not in deck
    n = staged.plan.chain.sphere_count
    seen: dict[int, tuple[float, float, float]] = {}
    for batch in staged.feed.batches:
        path = f"feed/batch_{batch.index:04d}.data" if batch.index else DATA_FILE
        if batch.index:
            assert f"read_data {path} add" in deck
        atoms = _atoms(staged.run_dir / path)
        assert sorted(atoms) == list(range((batch.first_straw - 1) * n + 1,
                                           (batch.first_straw - 1 + batch.count) * n + 1))
        shift = np.array([staged.feed.field_speed_m_s * batch.time_s, 0.0, staged.feed.lift_m])
        for i, p in atoms.items():
            assert np.allclose(np.array(p) + shift, field[i], atol=1e-6)
        seen.update(atoms)
    assert sorted(seen) == sorted(field)  # every parked stem enters, once


def _segments(log: Path) -> list[int]:
    return [int(a) for s, a in _LOOP.findall(log.read_text()) if int(s) > 0]


def _expected(prep: PreparedRun) -> list[int]:
    """Spheres in the run during each ``run`` of the release loop if only released straw
    is there."""
    n = prep.plan.chain.sphere_count
    out, count, done = [], 0, 0
    for b in prep.feed.batches:
        if b.step > done:
            out.append(count)
            done = b.step
        count += b.count * n
    if prep.plan.steps > done:
        out.append(count)
    return out


def test_a_first_batch_due_after_step_zero_waits_parked(tmp_path: Path) -> None:
    # LIGGGHTS cannot run a granular system without atoms: the first batch stays in the
    # first data file, parked, and moves down at its step
    spec = parse_spec({**SPEC, "forward_speed_m_s": 0.8})
    prep = prepare_run(spec, tmp_path / "slow", plan=_as(plan_run(spec), "staged"))
    first = prep.feed.batches[0]
    assert first.step > 0
    deck = prep.deck.read_text()
    assert deck.count("displace_atoms") == 1
    assert deck.index("displace_atoms") < deck.index("read_data feed/batch_0001.data add")
    assert len(_atoms(prep.run_dir / DATA_FILE)) == first.count * prep.plan.chain.sphere_count


@pytest.mark.liggghts
def test_a_staged_run_holds_only_released_straw_and_feeds_the_same(
        binary: Path, tmp_path: Path) -> None:
    staged, parked = _pair(tmp_path)
    results = {}
    for prep in (staged, parked):
        outcome = run_liggghts(prep.deck, prep.run_dir, timeout_s=600, binary=binary)
        results[prep.plan.fidelity.feed_insertion] = (_segments(outcome.log_path),
                                                      analyse(prep))
    total = staged.feed.straw_count * staged.plan.chain.sphere_count
    seg_staged, r_staged = results["staged"]
    seg_parked, r_parked = results["parked"]
    # staged: at every stage the run holds exactly the straw released so far, nothing
    # parked; parked: all of the run's straw from the first step
    assert seg_staged == _expected(staged)
    assert seg_staged[0] < total / 4 and seg_staged[-1] == total
    assert seg_parked == [total] * len(seg_parked)
    # the same straw enters the machine
    assert r_staged["straws_released"] == r_parked["straws_released"] == staged.feed.straw_count
    assert r_staged["straws_entered"] == r_parked["straws_entered"] > 0
