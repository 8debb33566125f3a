"""Each physics switch changes the physics it claims to: real LIGGGHTS, smoke fidelity.

Two kinds of evidence, chosen per switch by where its effect can be seen above the chaos of a
short run:

- *probes* (wet adhesion, moisture-dependent bonds, straw-ground contact): the run's own
  machine, materials, contact and bond lines (``render_probe_deck``: the very lines the
  switch writes into the device deck) with a few straws placed by the test. A smoke run has
  almost no straw-straw contacts (under one per frame, measured) and no straw resting on the
  field within 0.45 s, so in a device run these switches change nothing measurable;
- *device runs* (swinging flails, non-steady feed, blade wear): the chopper itself, switch
  on against the same point with the switch off, on the quantity the switch claims to change.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from solver.dem.calibration.deckparts import Box, write_data
from solver.dem.model.deck import (
    BREAKS_FILE,
    DATA_FILE,
    g,
    regroup_roots,
    render_probe_deck,
    rooting,
)
from solver.dem.model.flail import trailing_angle_rad
from solver.dem.model.plan import plan_run
from solver.dem.model.prepare import PreparedRun, prepare_run
from solver.dem.model.spec import parse_spec
from solver.dem.post.readers import BondBreak, Frame, read_breaks, read_dump
from solver.dem.runner import run_liggghts
from solver.dem.simulate import simulate

pytestmark = pytest.mark.liggghts

POINT: dict[str, Any] = {"rotor_speed_rpm": 2000, "forward_speed_m_s": 1.0,
                         "clearance_cm": 10.0, "fidelity": "smoke"}
PROBE_X = -0.9
"""Probes sit over the landing strip behind the outlet (its ground runs from x = -1.45 to
0.47 m), clear of every mesh but the ground; airborne probes well above the housing."""
PROBE_DUMP = "probe.dump"

Straws = list[NDArray[np.float64]]


@dataclass(frozen=True)
class Probe:
    prep: PreparedRun
    frame: Frame
    breaks: list[BondBreak]
    straws: Straws  # as placed


def straw_along_x(prep: PreparedRun, centre: tuple[float, float, float]) -> NDArray[np.float64]:
    """Sphere centres of one straw of the run's chain, straight along x about ``centre``."""
    rel = np.asarray(prep.plan.chain.positions((0.0, 0.0, 0.0), np.array([1.0, 0.0, 0.0])))
    return rel - rel.mean(axis=0) + np.asarray(centre)


def probe(physics: dict[str, Any], run_dir: Path, place: Callable[[PreparedRun], Straws],
          body: Callable[[PreparedRun], list[str]]) -> Probe:
    """Prepare the device run with ``physics``, put the probe's straws in its data file and run
    its machine with ``body`` instead of the feed."""
    prep = prepare_run(parse_spec({**POINT, "physics": physics, "dumps": "none"}), run_dir)
    straws = place(prep)
    write_data(run_dir / DATA_FILE, prep.plan.chain, straws,
               Box(lo=prep.box.lo, hi=prep.box.hi))
    deck = run_dir / "in.probe"
    deck.write_text(render_probe_deck(prep.plan, prep.deck_inputs, [
        *body(prep), f"write_dump all custom {PROBE_DUMP} id mol x y z vx vy vz"]))
    run_liggghts(deck, run_dir, timeout_s=300, log_name="log.probe")
    (frame,) = read_dump(run_dir / PROBE_DUMP)
    return Probe(prep, frame, read_breaks(run_dir / BREAKS_FILE), straws)


# ------------------------------------------------------------------ wet adhesion
HANG_S = 0.1
OVERLAP = 0.01
"""Initial overlap of the two straws' spheres, fraction of a contact diameter: touching."""


def hanging(adhesion: bool, run_dir: Path) -> tuple[float, int, float]:
    """Straw 2 touches straw 1 from below along its whole length; straw 1 is held (never
    integrated), straw 2 feels gravity. Returns (drop of straw 2, contacts at the end, rc)."""
    def place(prep: PreparedRun) -> Straws:
        rc = prep.plan.chain.contact_radius
        z = prep.geometry.domain.hi[2] + 0.1
        y = prep.plan.geometry.width_m / 2.0
        return [straw_along_x(prep, (PROBE_X, y, z)),
                straw_along_x(prep, (PROBE_X, y, z - 2.0 * rc * (1.0 - OVERLAP)))]

    def body(prep: PreparedRun) -> list[str]:
        return ["group active molecule 2", f"run {prep.plan.steps_for(HANG_S)}"]

    p = probe({"wet_adhesion": {"enabled": adhesion}}, run_dir, place, body)
    rc = p.prep.plan.chain.contact_radius
    top, low = p.frame.pos[p.frame.mol == 1], p.frame.pos[p.frame.mol == 2]
    drop = float(p.straws[1][:, 2].mean() - low[:, 2].mean())
    gaps = np.linalg.norm(top[:, None, :] - low[None, :, :], axis=2)
    return drop, int((gaps < 2.0 * rc).sum()), rc


def test_wet_adhesion_holds_a_straw_against_its_weight(tmp_path: Path) -> None:
    """The JKR pull-off (1.5 pi gamma R* = 5 mN per coarse contact) is ~30x a sphere's weight:
    a straw touching another from below hangs on it; without adhesion it falls freely."""
    wet_drop, wet_contacts, rc = hanging(True, tmp_path / "wet")
    dry_drop, dry_contacts, _ = hanging(False, tmp_path / "dry")
    free_fall = 0.5 * 9.81 * HANG_S**2  # 49 mm
    assert dry_drop > 0.9 * free_fall and dry_contacts == 0
    assert abs(wet_drop) < 0.1 * rc  # still in contact, a fraction of a radius away
    assert wet_contacts >= 25  # of the 30 sphere pairs along the straw


# ------------------------------------------------------------------ moisture bonds
PULL_SPEED = 0.5
"""m/s: one end of a held straw pulled away, ~1/150 of the chain's axial wave speed."""
PULL_S = 0.16
CLAMP = 3
"""spheres held at one end and pulled at the other."""


def pulled(physics: dict[str, Any], run_dir: Path) -> tuple[NDArray[np.float64], float, float]:
    """Tension test on the run's own bond lines: a straw along x in the air, its first
    ``CLAMP`` spheres held (never integrated), its last ``CLAMP`` moving away at
    ``PULL_SPEED`` (``freeze``: no force changes their velocity). Returns the clamp force
    history (t, F_x on the held end), the pulled end's displacement at the first break and
    the straw's length."""
    def place(prep: PreparedRun) -> Straws:
        z = prep.geometry.domain.hi[2] + 0.1
        return [straw_along_x(prep, (PROBE_X, prep.plan.geometry.width_m / 2.0, z))]

    def body(prep: PreparedRun) -> list[str]:
        n = prep.plan.chain.sphere_count
        every = prep.plan.steps_for(5e-4)
        return [f"group held id 1:{CLAMP}", f"group pulled id {n - CLAMP + 1}:{n}",
                f"group active id {CLAMP + 1}:{n}",
                f"velocity pulled set {g(PULL_SPEED)} 0 0 units box",
                "fix pull pulled freeze", "unfix grav",
                "compute clamp held reduce sum fx",
                "variable tp equal time", "variable fc equal c_clamp",
                f"fix clampf all ave/time {every} 1 {every} v_tp v_fc file clamp.txt",
                f"run {prep.plan.steps_for(PULL_S)}"]

    p = probe(physics, run_dir, place, body)
    rows = np.loadtxt(run_dir / "clamp.txt", comments="#")
    first = min((b.step for b in p.breaks), default=None)
    assert first is not None, "the pull must break the straw"
    dt = p.prep.plan.time_step_s
    return rows[:, 1:], PULL_SPEED * first * dt, p.prep.plan.chain.length


def test_wetter_straw_is_softer_and_weaker_in_tension(tmp_path: Path) -> None:
    """What the switch claims, measured on the run's own bond lines: at 92 % moisture (29.55
    points above the table's 62.45 %) the bonds are softer (stiffness x exp(-0.02 d) = 0.55)
    and weaker (strength x exp(-0.015 d) = 0.64). In a pull the clamp feels 0.55x the force
    at the same stretch, the straw breaks at 0.64x the force and, displacement-driven, after
    0.64/0.55 = 1.16x the stretch. (Whether wetter straw then chops more in the machine is a
    separate question: blades impose displacement, docs/device-record.md.)"""
    d = 92.0 - 62.45
    soft, weak = np.exp(-0.02 * d), np.exp(-0.015 * d)
    dry, dry_break, _ = pulled({}, tmp_path / "dry")
    wet, wet_break, _ = pulled({"moisture_bonds": {"enabled": True, "moisture_pct": 92.0}},
                               tmp_path / "wet")
    # the held end is pulled towards +x: the clamp force is positive while the straw holds
    half = 0.5 * dry_break / PULL_SPEED
    f_dry = np.interp(half, dry[:, 0], dry[:, 1])
    f_wet = np.interp(half, wet[:, 0], wet[:, 1])
    assert f_dry > 0
    assert f_wet / f_dry == pytest.approx(soft, rel=0.1)
    assert wet[:, 1].max() / dry[:, 1].max() == pytest.approx(weak, rel=0.1)
    assert wet_break / dry_break == pytest.approx(weak / soft, rel=0.1)


def test_moisture_switch_writes_the_scaled_bonds_into_the_deck_that_runs(tmp_path: Path
                                                                         ) -> None:
    """What the switch does change, read back from the run's own deck: at 92 % against the
    table's 62.45 %, strength x exp(-0.015 d) and stiffness x exp(-0.02 d)."""
    dry = prepare_run(parse_spec({**POINT}), tmp_path / "dry").plan.chain.bond
    wet = prepare_run(parse_spec({**POINT, "physics": {"moisture_bonds": {
        "enabled": True, "moisture_pct": 92.0}}}), tmp_path / "wet")
    coeff = next(ln for ln in wet.deck.read_text().splitlines() if ln.startswith("bond_coeff"))
    kn, kt, sigma, tau = (float(x) for x in coeff.split()[2:6])
    d = 92.0 - 62.45
    assert kn == pytest.approx(dry.normal_stiffness * np.exp(-0.02 * d), rel=1e-8)
    assert kt == pytest.approx(dry.tangential_stiffness * np.exp(-0.02 * d), rel=1e-8)
    assert sigma == pytest.approx(dry.normal_strength * np.exp(-0.015 * d), rel=1e-8)
    assert tau == pytest.approx(dry.tangential_strength * np.exp(-0.015 * d), rel=1e-8)


# ------------------------------------------------------------------ straw-ground contact
SLIDE_S = 0.3


def on_the_field(ground: bool, run_dir: Path) -> tuple[float, float, float]:
    """A straw laid at rest along the travel on the moving field (a conveyor at -v) behind the
    outlet. Returns (its mean x velocity, its lowest sphere's gap to the ground, rc)."""
    def place(prep: PreparedRun) -> Straws:
        rc = prep.plan.chain.contact_radius
        return [straw_along_x(prep, (PROBE_X, prep.plan.geometry.width_m / 2.0, rc + 1e-4))]

    def body(prep: PreparedRun) -> list[str]:
        return ["group active molecule 1", f"run {prep.plan.steps_for(SLIDE_S)}"]

    p = probe({"straw_ground": {"enabled": ground}}, run_dir, place, body)
    rc = p.prep.plan.chain.contact_radius
    return float(p.frame.vel[:, 0].mean()), float(p.frame.pos[:, 2].min() - rc), rc


def test_ground_friction_carries_straw_with_the_field(tmp_path: Path) -> None:
    """Off, the field is smooth: a straw on it stays put in the machine frame while the field
    slides under it. On, soil friction (mu g = 5.9 m/s^2) brings it to the field's speed
    within 0.17 s. Both keep it on the ground, not in it."""
    v = POINT["forward_speed_m_s"]
    smooth_vx, smooth_gap, rc = on_the_field(False, tmp_path / "smooth")
    soil_vx, soil_gap, _ = on_the_field(True, tmp_path / "soil")
    assert abs(smooth_vx) < 0.02 * v
    assert soil_vx == pytest.approx(-v, rel=0.05)
    for gap in (smooth_gap, soil_gap):
        assert -0.05 * rc < gap < 0.5 * rc


# ------------------------------------------------------------------ air under the rotor
LIFT_S = 0.1
INFLOW_RATIO = 0.1


def under_the_rotor(inflow_ratio: float, run_dir: Path) -> tuple[Probe, float]:
    """A straw lying at rest on the ground right under the turning rotor, below the tips'
    lowest pass, with air drag on; the air under the rotor rises at ``inflow_ratio`` x the
    tip speed. Returns the probe and the contact radius."""
    def place(prep: PreparedRun) -> Straws:
        rc = prep.plan.chain.contact_radius
        return [straw_along_x(prep, (0.0, prep.plan.geometry.width_m / 2.0, rc + 1e-4))]

    def body(prep: PreparedRun) -> list[str]:
        return ["group active molecule 1", f"run {prep.plan.steps_for(LIFT_S)}"]

    p = probe({"air_drag": {"enabled": True, "rotor_inflow_ratio": inflow_ratio}}, run_dir,
              place, body)
    return p, p.prep.plan.chain.contact_radius


def test_rotor_inflow_lifts_straw_off_the_ground_into_the_blades(tmp_path: Path) -> None:
    """In still air a straw on the ground under the rotor lies there, out of the blades'
    reach (the tips pass 50 mm above the ground): that is where a bench run's unchopped
    pieces end. With the rotor drawing air up at 0.1 x the tip speed (5.2 m/s at 2000
    rpm; 2.3 m/s bears a coarse segment) it rises into the tips and is struck."""
    still, rc = under_the_rotor(0.0, tmp_path / "still")
    assert still.breaks == []
    assert float(still.frame.pos[:, 2].max()) < 2.0 * rc
    drawn, _ = under_the_rotor(INFLOW_RATIO, tmp_path / "drawn")
    assert len(drawn.breaks) > 0
    assert "air rising at" in (tmp_path / "drawn" / "in.probe").read_text()


# ------------------------------------------------------------------ rooted stubble
def test_a_root_freed_behind_the_outlet_is_never_rooted_again(tmp_path: Path) -> None:
    """Two standing stems on the field, the deck's own rooting lines: stem 1's root starts
    just behind the outlet plane, knocked forward (+x) so that it comes back ahead of it;
    stem 2's root is ahead all along. After the regroup that the release loop runs at every
    batch, only stem 2's root may be held: re-freezing stem 1 would fix the velocity it had
    then (it once sent a root through the ground and out of the box). A held root keeps its
    velocity exactly, a free one does not."""
    def place(prep: PreparedRun) -> Straws:
        rc = prep.plan.chain.contact_radius
        x_out = prep.geometry.outlet.plane_x_m
        rel = np.asarray(prep.plan.chain.positions((0.0, 0.0, 0.0), np.array([0.0, 0.0, 1.0])))
        y = prep.plan.geometry.width_m / 2.0
        return [rel - rel[0] + np.array([x_out - 0.02, y, rc]),
                rel - rel[0] + np.array([x_out + 0.3, y, rc])]

    def body(prep: PreparedRun) -> list[str]:
        n = prep.plan.chain.sphere_count
        v = prep.plan.spec.forward_speed_m_s
        return [*rooting(prep.plan, prep.deck_inputs), f"group rootcand id 1 {n + 1}",
                "group active molecule 1:2", "group knocked molecule 1",
                "velocity knocked set 0.5 0 0 units box", "group field molecule 2",
                f"velocity field set {g(-v)} 0 0 units box",
                *regroup_roots(), f"run {prep.plan.steps_for(0.08)}",   # stem 1: back ahead
                *regroup_roots(), "write_dump all custom held.dump id mol x y z vx vy vz",
                f"run {prep.plan.steps_for(0.05)}"]

    p = probe({}, tmp_path, place, body)
    log = (tmp_path / "log.probe").read_text()
    held = [int(line.split()[0]) for line in log.splitlines()
            if line.endswith("atoms in group roots")]
    assert held == [0, 1, 1], held  # declared empty; then stem 2's root at each regroup
    (at_regroup,) = read_dump(tmp_path / "held.dump")
    n = p.prep.plan.chain.sphere_count
    root1, root2 = (int(np.searchsorted(p.frame.ids, a)) for a in (1, n + 1))
    before1, before2 = (int(np.searchsorted(at_regroup.ids, a)) for a in (1, n + 1))
    assert p.frame.pos[root1, 0] > p.prep.geometry.outlet.plane_x_m  # it did come back
    assert np.allclose(p.frame.vel[root2], at_regroup.vel[before2], rtol=0, atol=1e-12)
    assert not np.allclose(p.frame.vel[root1], at_regroup.vel[before1], rtol=0, atol=1e-6)


# ------------------------------------------------------------------ device runs
DEVICE: dict[str, Any] = {**POINT, "dumps": "none", "feed": {"stem_density_per_m2": 600}}
"""Twice the study's stem density, so ~22 straws enter in the 0.45 s of a smoke run."""
VARIANTS: dict[str, dict[str, Any]] = {
    "study": {},
    "non_steady_feed": {"non_steady_feed": {"enabled": True, "amplitude": 1.0,
                                            "period_s": 0.2}},
    "blade_wear": {"blade_wear": {"enabled": True, "worn_length_mm": 30.0}},
    "swinging_flails": {"swinging_flails": {"enabled": True, "tip_load_n": 400.0}},
}


def _device(args: tuple[str, str]) -> dict[str, Any]:
    name, out = args
    result = simulate(parse_spec({**DEVICE, "physics": VARIANTS[name]}), Path(out))
    rows = [row.split(",") for row in (Path(out) / "fragments.csv").read_text().splitlines()[1:]]
    # one row per straw: its root fragment (first sphere 0) carries the straw's entry time
    entries = [float(r[5]) for r in rows if r[1] == "0" and r[5] != ""]
    return {"responses": result.responses, "entries": entries,
            "trailing_deg": result.document["plan"].get("flail_trailing_deg"), "run_dir": out}


@pytest.fixture(scope="module")
def device(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict[str, Any]]:
    work = tmp_path_factory.mktemp("device")
    with ProcessPoolExecutor(max_workers=2) as pool:
        rows = list(pool.map(_device, [(n, str(work / n)) for n in VARIANTS]))
    return dict(zip(VARIANTS, rows, strict=True))


def inflow_variance(entries: list[float]) -> float:
    """Sample variance of the stems entering per 50 ms window (the run's own entry times)."""
    counts, _ = np.histogram(entries, np.arange(0.05, 0.4501, 0.05))
    return float(counts.var(ddof=1))


def test_non_steady_feed_makes_the_inflow_fluctuate(device: dict[str, dict[str, Any]]) -> None:
    """Measured at the front lip, after the stems' random inlet positions have smeared the
    schedule: same number of stems in, at least twice the window-to-window variance."""
    steady, fluct = device["study"], device["non_steady_feed"]
    assert abs(len(fluct["entries"]) - len(steady["entries"])) <= 3
    assert inflow_variance(fluct["entries"]) > 2.0 * inflow_variance(steady["entries"])


def test_worn_blades_chop_less(device: dict[str, dict[str, Any]]) -> None:
    """30 mm worn off the tips: less reach into the stubble and the chamber, so fewer bonds
    broken per straw that entered, less straw in qualifying pieces, less drive torque."""
    new, worn = device["study"]["responses"], device["blade_wear"]["responses"]
    per_straw = [r["bonds_broken"] / r["straws_entered"] for r in (new, worn)]
    assert per_straw[1] < 0.8 * per_straw[0]
    assert worn["chopping_rate_pct"] < new["chopping_rate_pct"]
    assert worn["torque_mean_nm"] < new["torque_mean_nm"]


def test_swinging_flails_run_with_the_trailed_rotor(device: dict[str, dict[str, Any]]) -> None:
    """The rotor that ran is the trailed one, turned by the moment-balance angle. That changes
    only the blades' pose; torque and breaks move within a smoke run's scatter (measured,
    docs/device-record.md). No lower peak torque is claimed: the quasi-static approximation
    has no recoil to absorb an impact."""
    swing = device["swinging_flails"]
    run = Path(swing["run_dir"])
    plan = plan_run(parse_spec({**DEVICE, "physics": VARIANTS["swinging_flails"]}))
    theta = trailing_angle_rad(plan.geometry, plan.spec.physics.swinging_flails,
                               plan.omega_rad_s, plan.params.blade_density)
    assert swing["trailing_deg"] == pytest.approx(np.degrees(theta))
    assert 15.0 < swing["trailing_deg"] < 25.0
    assert "mesh/rotor_swung.stl" in (run / "in.chopper").read_text()
    assert (run / "mesh" / "rotor_swung.stl").read_text() != \
        (run / "mesh" / "rotor_periodic.stl").read_text()
    assert swing["responses"]["bonds_broken"] > 0
