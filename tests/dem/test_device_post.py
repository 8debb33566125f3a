"""Post-processing pieces against hand-derived values (no LIGGGHTS)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import statsmodels.api as sm

from solver.dem.post.discharge import track
from solver.dem.post.fragments import broken_links, fragments, length_histogram, strikes
from solver.dem.post.readers import Frame, read_ave_time, read_breaks, read_dump
from solver.dem.post.responses import (
    chopping_rate,
    cv_pct,
    effective_pieces,
    field_passage_s,
    noise_cv_pct,
    ratio_se_pct,
    sampled_straws,
    steady_from,
    straw_tallies,
)
from solver.dem.post.zones import Reach, time_shares, unchopped_places
from solver.errors import SimulationError


def test_fragments_are_the_pieces_between_broken_bonds() -> None:
    # 2 straws of 10 spheres: straw 1 broken between spheres 2|3 and 6|7, straw 2 intact
    links = broken_links([(3, 4), (8, 7)], 10, 2)
    assert links == {(1, 2), (1, 6)}
    frags = fragments(2, 10, 0.01, 0.5, links)
    assert [(f.straw, f.first, f.spheres) for f in frags] == [(1, 0, 3), (1, 3, 4), (1, 7, 3),
                                                             (2, 0, 10)]
    assert sum(f.mass_kg for f in frags) == pytest.approx(10.0)
    assert list(frags[1].atom_ids(10)) == [4, 5, 6, 7]


def test_hit_events_merge_the_breaks_of_one_strike() -> None:
    # straw 1: a strike tearing out a sphere (two breaks 0.1 ms apart), another 20 ms
    # later; straw 2: one break; straw 3: breaks 3 ms apart are two events at a 2 ms gap
    breaks = [(1, 0.1000), (1, 0.1001), (2, 0.5), (1, 0.1201), (3, 0.2), (3, 0.203)]
    assert strikes(breaks, 0.002) == {1: 2, 2: 1, 3: 2}
    assert strikes(breaks, 0.005) == {1: 2, 2: 1, 3: 1}
    assert strikes([], 0.002) == {}


def test_a_bond_between_two_straws_is_refused() -> None:
    with pytest.raises(SimulationError):
        broken_links([(10, 11)], 10, 2)


def test_cv_is_the_sample_cv() -> None:
    m = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    assert cv_pct(m) == pytest.approx(np.std(m, ddof=1) / 3.0 * 100)
    assert cv_pct(np.array([1.0])) is None and cv_pct(np.zeros(5)) is None


def test_sampled_area_is_the_field_the_machine_has_passed() -> None:
    # outlet at x = -0.3, field at 1 m/s, run of 1 s: a straw released at t with front-most
    # point x is behind the outlet at the end iff x - (1 - t) < -0.3
    x_max = np.array([0.4, 0.4, 0.51, 0.2, 0.69])
    t_rel = np.array([0.0, 0.4, 0.2, 0.45, 0.0])
    got = sampled_straws(field_passage_s(x_max, t_rel, outlet_x_m=-0.3, forward_speed=1.0),
                         1.0)
    assert got == {1, 4, 5}
    slower = sampled_straws(field_passage_s(x_max, t_rel, outlet_x_m=-0.3, forward_speed=0.5),
                            1.0)
    assert slower == set()


def test_chopping_rate_counts_only_the_given_straws_without_stubble() -> None:
    # straw 1 cut into 3 x 10 spheres (100 mm pieces at 10 mm spacing), straw 2 whole
    frags = fragments(2, 30, 0.01, 1e-4, {(1, 9), (1, 19)})
    stubble = {0}  # straw 1's root piece
    rate, mass = chopping_rate(frags, {1}, stubble, qualifying_m=0.1)
    assert rate == pytest.approx(100.0) and mass == pytest.approx(20 * 1e-4)
    rate, mass = chopping_rate(frags, {1, 2}, stubble, qualifying_m=0.1)
    assert rate == pytest.approx(100.0 * 20 / 50) and mass == pytest.approx(50 * 1e-4)
    assert chopping_rate(frags, set(), stubble, qualifying_m=0.1) == (None, 0)


def test_length_histogram_is_a_mass_fraction() -> None:
    frags = fragments(1, 10, 0.01, 1.0, {(1, 1)})  # 20 mm + 80 mm
    h = length_histogram(frags, np.arange(0.0, 220.0, 20.0))
    assert h[1] == pytest.approx(0.2) and h[4] == pytest.approx(0.8) and h.sum() == 1.0


def test_readers(tmp_path: Path) -> None:
    (tmp_path / "d").write_text(
        "ITEM: TIMESTEP\n5\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS f p f\n0 1\n0 1\n0 1\n"
        "ITEM: ATOMS id mol x y z vx vy vz\n2 1 0.2 0 0 0 0 0\n1 1 0.1 0 0 1 0 0\n")
    (frame,) = read_dump(tmp_path / "d")
    assert frame.step == 5 and list(frame.ids) == [1, 2] and frame.vel[0, 0] == 1.0
    (tmp_path / "a").write_text("# c\n# c\n10 1 2\n20 3 4\n")
    assert read_ave_time(tmp_path / "a", 2).tolist() == [[10, 1, 2], [20, 3, 4]]
    (tmp_path / "b").write_text("# h\n7 1e-5 3 4 0 0 0 shear 1 2\n")
    (b,) = read_breaks(tmp_path / "b")
    assert (b.tag1, b.tag2, b.mode) == (3, 4, "shear")
    (tmp_path / "e").write_text("ITEM: TIMESTEP\n5\nITEM: NUMBER OF ATOMS\n0\nITEM: BOX\n0\n0\n0\n"
                                "ITEM: ATOMS id x y z\n")
    with pytest.raises(SimulationError):
        read_dump(tmp_path / "e")


def test_track_entry_exit_and_hold_up_on_a_periodic_slice() -> None:
    # two straws of 3 spheres (ids 1-3, 4-6), straw 1 cut after its first sphere; lip at
    # x = 0, outlet plane at x = -1; slice 0.2 m wide, straw 1 lies across the seam
    frags = fragments(2, 3, 0.01, 1.0, {(1, 0)})  # pieces: [1], [2, 3], [4, 5, 6]

    def frame(step: int, xs: list[float]) -> Frame:
        ids = np.arange(1, 7)
        y = np.array([0.19, 0.01, 0.195, 0.1, 0.1, 0.1])
        pos = np.column_stack([xs, y, np.zeros(6)])
        return Frame(step=step, ids=ids, mol=np.array([1, 1, 1, 2, 2, 2]), pos=pos,
                     vel=np.zeros((6, 3)))

    frames = [frame(0, [0.5] * 6),
              frame(10, [-0.2, 0.3, 0.3, 0.5, 0.5, 0.5]),          # straw 1 enters
              frame(20, [-0.5, -1.2, -1.3, -0.1, 0.2, 0.2]),       # piece [2,3] leaves
              frame(30, [-1.5, -1.5, -1.5, -0.5, -0.5, -0.5])]     # piece [1] leaves
    d = track(frames, frags, 3, 0.1, lip_x=0.0, outlet_x=-1.0, width=0.2, excluded={2})
    assert d.entry_time_s == {1: 1.0, 2: 2.0}
    assert d.exit_time_s == [3.0, 2.0, None]  # straw 2 (excluded) is never tracked
    assert d.exit_y_m[1] == pytest.approx(0.0025, abs=1e-9)  # circular mean of 0.01, 0.195
    assert d.retained_kg.tolist() == [0.0, 3.0, 1.0, 0.0]  # all of straw 1 once it entered
    assert d.discharged_kg.tolist() == [0.0, 0.0, 2.0, 3.0]


def test_steady_state_starts_when_the_first_fed_field_has_passed() -> None:
    x_max = np.array([0.5, 0.45, 0.6])
    t_rel = np.array([0.0, 0.1, 0.05])
    # passages end at 0.8, 0.85 and 0.95 s behind an outlet at x = -0.3 (1 m/s)
    passage = field_passage_s(x_max, t_rel, outlet_x_m=-0.3, forward_speed=1.0)
    got = steady_from(passage, 1.6)
    assert got == pytest.approx(0.8)
    assert steady_from(passage, 0.7) is None


def test_straw_tallies_are_per_straw_and_leave_out_stubble() -> None:
    frags = fragments(3, 30, 0.01, 1e-4, {(1, 9), (1, 19), (3, 4)})
    chopped, counted = straw_tallies(frags, {1, 2, 3}, {0}, qualifying_m=0.1)
    # straw 1: root piece left out, two 100 mm pieces; straw 2 whole (300 mm); straw 3: a
    # 50 mm piece and a 250 mm one
    assert chopped.tolist() == pytest.approx([20e-4, 0.0, 5e-4])
    assert counted.tolist() == pytest.approx([20e-4, 30e-4, 30e-4])
    rate, _ = chopping_rate(frags, {1, 2, 3}, {0}, qualifying_m=0.1)
    assert rate == pytest.approx(100.0 * chopped.sum() / counted.sum())


def test_chopping_rate_counting_error_is_the_ratio_estimators() -> None:
    # Independent checks: statsmodels' weighted fit of chopped = R x counted (weights 1 /
    # counted gives R = sum c / sum m) with HC1 errors, and a bootstrap over the straws.
    rng = np.random.default_rng(11)
    counted = rng.uniform(0.8, 1.2, 47)
    chopped = np.where(rng.random(47) < 0.8, counted, counted * rng.uniform(0.3, 0.9, 47))
    fit = sm.WLS(chopped, counted, weights=1.0 / counted).fit(cov_type="HC1")
    se = ratio_se_pct(chopped, counted)
    assert fit.params[0] == pytest.approx(chopped.sum() / counted.sum())
    assert se == pytest.approx(100.0 * fit.bse[0], rel=1e-9)
    pick = rng.integers(0, 47, (20000, 47))
    boot = chopped[pick].sum(axis=1) / counted[pick].sum(axis=1) * 100.0
    assert se == pytest.approx(float(boot.std()) * np.sqrt(47 / 46), rel=0.05)
    assert ratio_se_pct(counted, counted) == pytest.approx(0.0)  # every straw chopped
    assert ratio_se_pct(chopped[:1], counted[:1]) is None


def test_throwing_noise_floor_is_the_cv_of_randomly_landing_pieces() -> None:
    # Independent check by simulation: throw the same pieces into 5 areas at random many
    # times; the root mean square of R2's own sample CV matches sqrt(K / n_eff).
    rng = np.random.default_rng(7)
    masses = rng.lognormal(-9.0, 0.8, 60)
    k = 5
    cvs = [cv_pct(np.bincount(rng.integers(0, k, masses.size), weights=masses, minlength=k))
           for _ in range(4000)]
    rms = float(np.sqrt(np.mean(np.square(np.array(cvs, dtype=float)))))
    assert noise_cv_pct(masses, k) == pytest.approx(rms, rel=0.03)
    assert effective_pieces(np.ones(40)) == pytest.approx(40.0)
    assert effective_pieces(np.array([1.0, 1e-9, 1e-9])) == pytest.approx(1.0, rel=1e-6)
    assert noise_cv_pct(np.ones(500), 5) == pytest.approx(10.0)  # the study's R2 scale
    assert noise_cv_pct(np.ones(3), 1) is None


def test_time_shares_count_sphere_frames_by_zone_from_the_first_break() -> None:
    reach = Reach(axis_z_m=0.3, pin_radius_m=0.12, tip_radius_m=0.25, ground_reach_z_m=0.05,
                  outlet_x_m=-0.33, lip_x_m=0.35)
    # straw 1 (ids 1-3): on the ground (z 0.01), in the blades' reach (0.2 below the axis),
    # beyond the tips (0.3 from the axis); straw 2 (ids 4-6): inside the pin circle, one
    # sphere thrown out behind the outlet, and id 6 is stubble
    pos = np.array([[0.0, 0, 0.01], [0.0, 0, 0.1], [0.3, 0, 0.3],
                    [0.0, 0, 0.25], [-0.5, 0, 0.1], [0.1, 0, 0.02]])
    frames = [Frame(step=s, ids=np.arange(1, 7), mol=np.array([1, 1, 1, 2, 2, 2]), pos=pos,
                    vel=np.zeros((6, 3))) for s in (0, 10, 20)]
    # straw 1 first broke at step 10, straw 2 at step 0 (dt 1 s)
    got = time_shares(frames, {1, 2}, {1: 10.0, 2: 0.0}, 1.0, reach, {6})
    # counted: straw 2's id 4 in 3 frames; straw 1's three spheres in 2 frames
    assert got == pytest.approx({"inside_pins": 300 / 9, "blades": 200 / 9,
                                 "beyond_tips": 200 / 9, "ground": 200 / 9})
    assert time_shares(frames, {1}, {}, 1.0, reach, set()) is None  # never broken


def test_unchopped_places_sort_the_long_pieces_by_where_they_end() -> None:
    reach = Reach(axis_z_m=0.3, pin_radius_m=0.12, tip_radius_m=0.25, ground_reach_z_m=0.05,
                  outlet_x_m=-0.33, lip_x_m=0.35)
    # five pieces of two spheres each: on the ground under the rotor, up in the chamber,
    # behind the outlet, ahead of the lip, and one taken out of the run (ids 9-10 not in
    # the frame), which discharged_straw: removed does only behind the machine: thrown
    pos = np.array([[0.0, 0, 0.01], [0.1, 0, 0.02], [0.0, 0, 0.2], [0.1, 0, 0.3],
                    [-0.5, 0, 0.0], [-0.4, 0, 0.0], [0.5, 0, 0.0], [0.6, 0, 0.0]])
    frame = Frame(step=0, ids=np.arange(1, 9), mol=np.ones(8, dtype=np.int64), pos=pos,
                  vel=np.zeros((8, 3)))
    pieces = [(np.array([1, 2]), 4.0), (np.array([3, 4]), 3.0), (np.array([5, 6]), 2.0),
              (np.array([7, 8]), 1.0), (np.array([9, 10]), 5.0)]
    got = unchopped_places(frame, pieces, reach)
    assert got == pytest.approx({"under_rotor": 400 / 15, "in_chamber": 300 / 15,
                                 "thrown": 700 / 15, "ahead": 100 / 15})
    # a piece straddling the tips' lowest pass counts by its centre (z 0.04: on the ground)
    frame2 = Frame(step=0, ids=np.array([1, 2]), mol=np.ones(2, dtype=np.int64),
                   pos=np.array([[0.0, 0, 0.01], [0.0, 0, 0.07]]), vel=np.zeros((2, 3)))
    assert unchopped_places(frame2, [(np.array([1, 2]), 1.0)], reach)["under_rotor"] == 100.0
    assert unchopped_places(frame, [], reach) is None
