"""The default straw over the corners of the study's factor box, for real, at smoke fidelity.

The straw is the study's as EDEM ran it (docs/straw-model.md section 3: stress criterion and
loss of contact). Before that reading, these corners failed with "Lost atoms" or straw at 4-7x
the blade tip speed: bonds that needed ~11x their length of stretch to break stored the work of
the prescribed-motion blades against the rooted stem base and released it into the free top.
A straw that breaks when it should takes that energy away; nothing here clamps a velocity.

Eight runs of ~10 s each, two at a time (about 50 s on two shared cores).
"""

from __future__ import annotations

import itertools
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import pytest

from solver.dem.model.spec import parse_spec
from solver.dem.simulate import simulate
from solver.errors import SimulationError

pytestmark = pytest.mark.liggghts

CORNERS = list(itertools.product((1800.0, 2200.0), (0.8, 1.2), (8.0, 12.0)))
"""The study's Box-Behnken box (A rpm, B m/s, C cm) at its extremes."""
WHIP_FACTOR = 2.0
"""A stem struck by a blade can whip its free end to about twice the tip speed; faster means
energy came from somewhere other than the blade's push (docs/device-record.md)."""


def _corner(args: tuple[tuple[float, float, float], str]) -> dict[str, Any]:
    (a, b, c), out = args
    spec = parse_spec({"rotor_speed_rpm": a, "forward_speed_m_s": b, "clearance_cm": c,
                       "fidelity": "smoke", "dumps": "none"})
    try:
        result = simulate(spec, Path(out))
    except SimulationError as err:
        return {"corner": (a, b, c), "status": "failed", "reason": err.message}
    plan = result.document["plan"]
    tip = plan["omega_rad_s"] * result.document["geometry"]["blade_tip_radius_m"]
    return {"corner": (a, b, c), "status": result.status, "tip_speed": tip,
            **{k: result.responses[k] for k in ("max_straw_speed_m_s", "bonds_broken",
                                                "bonds_total", "straws_entered")}}


@pytest.fixture(scope="module")
def corners(tmp_path_factory: pytest.TempPathFactory) -> list[dict[str, Any]]:
    work = tmp_path_factory.mktemp("corners")
    tasks = [(c, str(work / f"run-{i}")) for i, c in enumerate(CORNERS)]
    with ProcessPoolExecutor(max_workers=2) as pool:
        return list(pool.map(_corner, tasks))


def test_every_corner_completes(corners: list[dict[str, Any]]) -> None:
    failed = [(r["corner"], r.get("reason")) for r in corners if r["status"] != "completed"]
    assert not failed


def test_no_straw_faster_than_a_physical_whip(corners: list[dict[str, Any]]) -> None:
    for r in corners:
        assert math.isfinite(r["max_straw_speed_m_s"]), r["corner"]
        assert r["max_straw_speed_m_s"] < WHIP_FACTOR * r["tip_speed"], r


def test_blades_break_some_bonds_but_not_all(corners: list[dict[str, Any]]) -> None:
    for r in corners:
        assert r["straws_entered"] >= 1, r["corner"]
        assert r["bonds_broken"] < r["bonds_total"], r["corner"]
    assert all(r["bonds_broken"] > 0 for r in corners if r["corner"][0] == 2200.0)


def test_faster_rotor_breaks_more(corners: list[dict[str, Any]]) -> None:
    """Per straw that entered, the 2200 rpm corners break more bonds than the 1800 rpm ones
    (the study's chopping rate rises with rotor speed; here only its cause is checked)."""
    def per_straw(rpm: float) -> float:
        rows = [r for r in corners if r["corner"][0] == rpm]
        return sum(r["bonds_broken"] for r in rows) / sum(r["straws_entered"] for r in rows)

    assert per_straw(2200.0) > per_straw(1800.0)
