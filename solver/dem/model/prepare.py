"""Write one run's inputs into its directory: meshes, data file, deck, plan.

Everything is derived from the validated specification; this is the last step before
LIGGGHTS starts and the first one that touches the disk. Any InputError has already been
raised by :func:`solver.dem.model.plan.plan_run` or the feed planner by then.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from solver.dem.geometry import GeometryFiles, build_geometry
from solver.dem.model.datafile import SimulationBox, simulation_box, write_data_file
from solver.dem.model.deck import DATA_FILE, DeckInputs, render_deck
from solver.dem.model.feed import FeedPlan, plan_feed
from solver.dem.model.flail import swing_rotor, trailing_angle_rad
from solver.dem.model.periodic import drop_end_caps
from solver.dem.model.plan import RunPlan, plan_run
from solver.dem.model.spec import RunSpec

DECK_FILE = "in.chopper"
MESH_DIR = "mesh"


@dataclass(frozen=True)
class PreparedRun:
    """A run directory ready for LIGGGHTS."""

    run_dir: Path
    plan: RunPlan
    feed: FeedPlan
    geometry: GeometryFiles
    box: SimulationBox
    deck: Path
    flail_trailing_deg: float | None
    deck_inputs: DeckInputs

    def summary(self) -> dict[str, Any]:
        out = self.plan.summary()
        out["straws_planned"] = self.feed.straw_count
        out["release_batches"] = len(self.feed.batches)
        out["flail_trailing_deg"] = self.flail_trailing_deg
        out["box"] = {"lo": list(self.box.lo), "hi": list(self.box.hi)}
        return out


def prepare_run(spec: RunSpec, run_dir: Path, *, plan: RunPlan | None = None,
                feed: FeedPlan | None = None) -> PreparedRun:
    """Plan (validating everything), then write meshes, data file and deck. ``feed``: a
    feed planned before for the same plan (placing a study's 1440 stems takes minutes; a
    benchmark comparing decks of one point places them once)."""
    plan = plan or plan_run(spec)
    run_dir = Path(run_dir)
    geo = build_geometry(plan.geometry, run_dir / MESH_DIR)
    files: dict[str, str] = {str(p.name): f"{MESH_DIR}/{p.path.name}" for p in geo.parts}
    rotor = geo.rotor
    if plan.geometry.ends == "periodic":
        rotor, _ = drop_end_caps(rotor, run_dir / MESH_DIR / "rotor_periodic.stl",
                                 plan.geometry.width_m)
        files["rotor"] = f"{MESH_DIR}/{rotor.name}"
    trailing: float | None = None
    if spec.physics.swinging_flails.enabled:
        theta = trailing_angle_rad(plan.geometry, spec.physics.swinging_flails,
                                   plan.omega_rad_s, plan.params.blade_density)
        swing_rotor(rotor, run_dir / MESH_DIR / "rotor_swung.stl", plan.geometry,
                    geo.rotor_axis, theta)
        files["rotor"] = f"{MESH_DIR}/rotor_swung.stl"
        trailing = theta * 180.0 / 3.141592653589793
    feed = feed or plan_feed(plan, geo.inlet, geo.domain.hi[2])
    box = simulation_box(plan, feed, geo.domain, geo.inlet)
    write_data_file(run_dir / DATA_FILE, plan, feed, box)
    (run_dir / "dump").mkdir(parents=True, exist_ok=True)
    deck = run_dir / DECK_FILE
    inputs = DeckInputs(geometry=geo, mesh_files=files, box=box)
    deck.write_text(render_deck(plan, feed, inputs), encoding="ascii")
    (run_dir / "spec.json").write_text(json.dumps(spec.canonical(), indent=2) + "\n")
    return PreparedRun(run_dir=run_dir, plan=plan, feed=feed, geometry=geo, box=box,
                       deck=deck, flail_trailing_deg=trailing, deck_inputs=inputs)
