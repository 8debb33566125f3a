"""DemEffects answers several requests from one pool of runs: each request gets its own
(settings, seeds) block, in order, and a run two requests share is one directory.

The runs here are the finished ones a work directory already holds (a resumed bench, a
repeated strength): ``result.json`` with the run's key, which DemEffects reuses instead of
running LIGGGHTS. That is the path this checks, without spending LIGGGHTS runs on it;
``tests/dem/test_discrepancy_dem.py`` checks that a missing run is a real LIGGGHTS run.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from solver.dem.model.spec import parse_spec
from solver.discrepancy.dem import DemEffects
from solver.study import study_from_mapping
from tests.dem.test_discrepancy_dem import DOC

NAMES = ("rotor_speed", "forward_speed", "clearance")


def _stored(sim: DemEffects, work: Path, point: dict[str, float], effects: dict[str, float],
            seed: int) -> float:
    """A finished run in its key's directory; its chopping rate encodes what it is."""
    spec = parse_spec(sim.spec_data(point, effects, seed))
    value = point["rotor_speed"] + 10 * seed + sum(effects.values())
    d = work / spec.key()
    d.mkdir(parents=True)
    (d / "result.json").write_text(json.dumps({
        "status": "completed", "key": spec.key(),
        "responses": {"chopping_rate_pct": value, "bonds_broken": -value}}))
    return value


def test_requests_in_one_pool_get_their_own_blocks_in_order(tmp_path: Path) -> None:
    study = study_from_mapping(DOC)
    sim = DemEffects(study, tmp_path, jobs=2)
    rows = np.array([[1800.0, 1.0, 10.0], [2200.0, 1.1, 11.0]])
    requests = [(rows, {}, [1, 2]), (rows[1:], {"blade_wear": 30.0}, [3]),
                (rows[:1], {}, [2])]  # the last is a run the first asks as well
    expect = []
    for settings, effects, seeds in requests[:2]:
        expect.append(np.array([[_stored(sim, tmp_path, dict(zip(NAMES, r, strict=True)),
                                         effects, s) for s in seeds] for r in settings]))
    out = sim.simulate_many(requests)
    assert [o["chopping_rate"].shape for o in out] == [(2, 2), (1, 1), (1, 1)]
    np.testing.assert_array_equal(out[0]["chopping_rate"], expect[0])
    np.testing.assert_array_equal(out[1]["chopping_rate"], expect[1])
    np.testing.assert_array_equal(out[1]["bonds_broken"], -expect[1])
    assert out[2]["chopping_rate"][0, 0] == expect[0][0, 1]
    assert len(list(tmp_path.iterdir())) == 5  # nothing run, nothing added
    # one simulate is the one-request pool
    np.testing.assert_array_equal(sim.simulate(*requests[0])["chopping_rate"], expect[0])
