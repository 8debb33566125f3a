"""Turn one finished run directory into responses, CSV time series and plots.

Reads only the run's own output (dumps with molecule ids, the bond style's break events,
the rotor torque and straw energy files) plus the plan it was rendered from.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np

from solver.dem.model.deck import (
    BREAKS_FILE,
    DUMP_FILE,
    ENERGY_FILE,
    FINAL_DUMP,
    TORQUE_FILE,
    removal_bounds,
)
from solver.dem.model.prepare import PreparedRun
from solver.dem.post.discharge import Discharge, track
from solver.dem.post.fragments import Fragment, broken_links, fragments, strikes
from solver.dem.post.plots import write_plots
from solver.dem.post.readers import BondBreak, Frame, read_ave_time, read_breaks, read_dump
from solver.dem.post.responses import (
    Series,
    drive_responses,
    field_passage_s,
    is_chopped,
    sampled_straws,
    steady_from,
    straw_responses,
)
from solver.dem.post.zones import Reach, time_shares, unchopped_places
from solver.errors import SimulationError


def read_series(run_dir: Path) -> Series:
    tq = read_ave_time(run_dir / TORQUE_FILE, 6)
    en = read_ave_time(run_dir / ENERGY_FILE, 6)
    return Series(t=tq[:, 1], torque=tq[:, 2], power=tq[:, 3], force=tq[:, 4:7],
                  e_t=en[:, 1], ke_trans=en[:, 2], ke_rot=en[:, 3], bonds_intact=en[:, 4],
                  bonds_broken=en[:, 5], vmax=en[:, 6])


def _stubble(prep: PreparedRun, frags: list[Fragment]) -> set[int]:
    """Root pieces of rooted stems no taller than the blades' lowest reach: the stubble the
    machine leaves standing by design, neither chopped nor unchopped straw. A longer root
    piece (a stem the blades missed or cut high) stays in the balance as unchopped."""
    feed = prep.plan.spec.feed
    if not (feed.rooted and feed.mode == "standing"):
        return set()
    reach = prep.plan.geometry.tip_ground_gap_m + 2.0 * prep.plan.chain.spacing
    return {j for j, f in enumerate(frags) if f.first == 0 and f.length_m <= reach}


PARTNER_REMOVED = "partner_missing"
"""The bond style's mode for a bond whose partner is not in the run any more."""


def _check_removed(frags: list[Fragment], disc: Discharge, final: Frame,
                   spheres_per_straw: int, excluded: set[int]) -> None:
    """Every piece of entered straw no longer whole in the final frame must have been seen
    leaving first (the deck deletes only landed straw a chain length behind the outlet
    plane, at dump steps): else the throwing response would have lost its mass."""
    ids = final.ids
    for j, f in enumerate(frags):
        if j in excluded or f.straw not in disc.entry_time_s or disc.exit_time_s[j] is not None:
            continue
        atoms = f.atom_ids(spheres_per_straw)
        if np.isin(atoms, ids).all():
            continue
        raise SimulationError(f"straw {f.straw} (spheres {f.first}..{f.first + f.spheres - 1}) "
                              "left the run before a dump saw it leave the machine",
                              field="post.discharge", retryable=False)


def _how_broken(prep: PreparedRun, breaks: list[BondBreak], frags: list[Fragment],
                frames: list[Frame], basis: set[int], excluded: set[int]) -> dict[str, Any]:
    """How R1's straws were broken: strikes per straw (:func:`strikes`, breaks merged
    within half the interval between two blades of a row passing one place; a straw never
    struck counts 0), the mass share of pieces of one sphere (what a strike tears out of a
    coarse chain), where the straws spent their time once first broken
    (:func:`time_shares`), and where the unchopped pieces are at the end
    (:func:`unchopped_places`)."""
    n = prep.plan.chain.sphere_count
    summary = prep.geometry.summary
    per_row = int(summary["blades_per_row"])
    gap = 0.5 * 60.0 / (prep.plan.spec.rotor_speed_rpm * per_row)
    by_straw = [((b.tag1 - 1) // n + 1, b.time_s) for b in breaks]
    events = strikes(by_straw, gap)
    first: dict[int, float] = {}
    for s, t in by_straw:
        first[s] = min(first.get(s, t), t)
    counted = [f for j, f in enumerate(frags) if f.straw in basis and j not in excluded]
    mass = sum(f.mass_kg for f in counted)
    reach = Reach(axis_z_m=float(summary["axis_height_m"]),
                  pin_radius_m=float(summary["pin_radius_m"]),
                  tip_radius_m=float(summary["blade_tip_radius_m"]),
                  ground_reach_z_m=float(summary["tip_ground_gap_m"]),
                  outlet_x_m=prep.geometry.outlet.plane_x_m,
                  lip_x_m=float(summary["front_lip_x_m"]))
    stubble_ids = {int(i) for j in excluded for i in frags[j].atom_ids(n)}
    qualifying = prep.plan.spec.qualifying_length_mm / 1000.0
    long_pieces = [(f.atom_ids(n), f.mass_kg) for f in counted if not is_chopped(f, qualifying)]
    return {"strikes_per_straw": (float(np.mean([events.get(s, 0) for s in basis]))
                                  if basis else None),
            "single_sphere_mass_pct": (100.0 * sum(f.mass_kg for f in counted if f.spheres == 1)
                                       / mass if mass > 0 else None),
            "straw_time_share_pct": time_shares(frames, basis, first, prep.plan.time_step_s,
                                                reach, stubble_ids),
            "unchopped_place_pct": unchopped_places(frames[-1], long_pieces, reach)}


def analyse(prep: PreparedRun) -> dict[str, Any]:
    """All responses of the run; writes CSVs and plots next to the outputs."""
    run_dir = prep.run_dir
    plan = prep.plan
    n = plan.chain.sphere_count
    straws = prep.feed.straw_count
    events = read_breaks(run_dir / BREAKS_FILE)
    # a bond whose partner the deck deleted (discharged_straw: removed) was not broken:
    # the piece was taken out whole, as it was
    breaks = [b for b in events if b.mode != PARTNER_REMOVED]
    links = broken_links(((b.tag1, b.tag2) for b in breaks), n, straws)
    frags = fragments(straws, n, plan.chain.spacing, plan.chain.sphere_mass, links)
    excluded = _stubble(prep, frags)
    frames = read_dump(run_dir / DUMP_FILE) + read_dump(run_dir / FINAL_DUMP)
    width = plan.geometry.width_m if plan.geometry.ends == "periodic" else None
    summary = prep.geometry.summary
    disc = track(frames, frags, n, plan.time_step_s, float(summary["front_lip_x_m"]),
                 prep.geometry.outlet.plane_x_m, width, excluded)
    _check_removed(frags, disc, frames[-1], n, excluded)
    series = read_series(run_dir)
    end = plan.simulated_time_s
    feed_mass_rate = plan.feed_rate_stems_s * plan.chain.mass
    out: dict[str, Any] = {}
    feed = prep.feed
    passage = field_passage_s(np.array([p[:, 0].max() for p in feed.release_positions]),
                              feed.release_time_s, outlet_x_m=prep.geometry.outlet.plane_x_m,
                              forward_speed=feed.field_speed_m_s)
    sampled = sampled_straws(passage, end)
    out.update(straw_responses(
        frags, disc, excluded=excluded, sampled=sampled,
        steady_from_s=steady_from(passage, end),
        qualifying_m=plan.spec.qualifying_length_mm / 1000.0,
        areas=plan.geometry.sampling_areas, width_strips=plan.geometry.width_sampling_areas,
        width_m=plan.geometry.width_m, forward_speed=plan.spec.forward_speed_m_s,
        end_time_s=end, feed_mass_rate=feed_mass_rate))
    first_entry = min(disc.entry_time_s.values()) if disc.entry_time_s else None
    out.update(drive_responses(series, first_entry))
    out["bonds_broken"] = len(breaks)
    out["bonds_cut_by_removal"] = len(events) - len(breaks)
    gone_x, gone_z = removal_bounds(plan, prep.geometry.outlet.plane_x_m)
    # breaks where the removal would take the straw out (those of straw removed later
    # than they happened are in any deck): with the straw kept, what removal could miss
    out["bonds_broken_in_removal_region"] = sum(1 for b in breaks if b.x_m < gone_x
                                                and b.z_m < gone_z)
    # the straws R1 was taken over (straw_responses decides the basis)
    basis = sampled if out["chopping_rate_basis"] == "sampled_area" else set(disc.entry_time_s)
    out.update(_how_broken(prep, breaks, frags, frames, basis, excluded))
    out["bonds_total"] = straws * (n - 1)
    out["bond_break_modes"] = {m: sum(1 for b in breaks if b.mode == m)
                               for m in sorted({b.mode for b in breaks})}
    out["straws_released"] = int(sum(b.count for b in prep.feed.batches))
    out["stubble_mass_kg"] = sum(frags[j].mass_kg for j in excluded)
    out["max_straw_speed_m_s"] = float(series.vmax.max()) if series.vmax.size else None
    _write_csvs(run_dir, series, disc, frags)
    out["plots"] = write_plots(run_dir / "plots", series, out)
    return out


def _write_csvs(run_dir: Path, s: Series, disc: Discharge, frags: list[Fragment]) -> None:
    with (run_dir / "torque.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_s", "torque_nm", "power_w", "force_x_n", "force_y_n", "force_z_n"])
        w.writerows(np.column_stack([s.t, s.torque, s.power, s.force]).tolist())
    with (run_dir / "energy.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_s", "ke_translational_j", "ke_rotational_j", "bonds_intact",
                    "bonds_broken", "max_speed_m_s"])
        w.writerows(np.column_stack([s.e_t, s.ke_trans, s.ke_rot, s.bonds_intact,
                                     s.bonds_broken, s.vmax]).tolist())
    with (run_dir / "chamber.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_s", "retained_kg", "discharged_kg"])
        w.writerows(np.column_stack([disc.frame_times_s, disc.retained_kg,
                                     disc.discharged_kg]).tolist())
    with (run_dir / "fragments.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["straw", "first_sphere", "spheres", "length_mm", "mass_kg",
                    "entered_s", "discharged_s", "discharge_y_m"])
        for j, f in enumerate(frags):
            w.writerow([f.straw, f.first, f.spheres, f.length_m * 1000.0, f.mass_kg,
                        disc.entry_time_s.get(f.straw, ""),
                        "" if disc.exit_time_s[j] is None else disc.exit_time_s[j],
                        "" if disc.exit_y_m[j] is None else disc.exit_y_m[j]])


def prune_dumps(run_dir: Path, policy: str) -> list[str]:
    """Apply the dump policy; returns the dump files kept."""
    traj, final = run_dir / DUMP_FILE, run_dir / FINAL_DUMP
    if policy in ("final", "none"):
        traj.unlink(missing_ok=True)
    if policy == "none":
        final.unlink(missing_ok=True)
    return [str(p.relative_to(run_dir)) for p in (traj, final) if p.exists()]
