"""The study's responses and the diagnostics around them, from one run's own output.

R1 chopping rate = mass in fragments no longer than the qualifying length / straw mass in
the *sampled area* (the study's definition: it weighed the straw on a stretch of field the
machine had passed over). In a run that is the straw whose whole field footprint has passed
the outlet plane by the end (the machine has gone over it), wherever its pieces are now:
thrown, still in the chamber or lying behind. Rooted stubble left standing is neither
chopped nor unchopped. Until the first straw is in the sampled area (a short run sees only
the start-up) R1 falls back to all straw that entered the chamber, and
``chopping_rate_basis`` says which basis it is; both figures are always reported.

R2 throwing uniformity = coefficient of variation (sample standard deviation / mean) of the
discharged mass over 5 sampling areas along the pass. The machine travels at the forward
speed, so straw thrown in equal time windows lands on equal, successive stretches of
ground: window k of the discharge period is area k, each (period x speed / 5) long. The
period is the machine's working state, from the moment the first fed field has passed under
it (the chamber has filled; ``throwing_basis`` "steady") to the end; a run too short for
that uses the whole discharge from the first straw out ("start_up"), which the filling
chamber dominates. Across the width the same CV over equal strips is reported as an extra.

A slice of the machine throws tens of pieces in a run, the field thousands: R2 of a run is
then mostly counting noise. ``throwing_cv_noise_pct`` says how much: the CV the same pieces
would give if each landed in a random area: its root mean square is sqrt(K / n_eff) with
n_eff = M^2 / sum m^2 (Kish's effective number of pieces, M their mass, K areas; the sample
CV, as R2 is). An R2 near it says nothing about
the machine's uniformity; the study's 8-11 % needs n_eff of a few hundred.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from solver.dem.post.discharge import Discharge
from solver.dem.post.fragments import Fragment, length_histogram

LENGTH_BIN_EDGES_MM = np.arange(0.0, 220.0, 20.0)
BLOCKAGE_SLOPE_FRACTION = 0.5
"""Blocked: over the second half of the loaded period the retained mass grows faster than
this fraction of the feed's mass rate (the chamber keeps what it is fed)."""


def cv_pct(values: NDArray[np.float64]) -> float | None:
    """Sample CV in percent; None when it is undefined (fewer than 2 bins, no mass)."""
    if values.size < 2 or values.mean() <= 0.0:
        return None
    return float(values.std(ddof=1) / values.mean() * 100.0)


def effective_pieces(masses: NDArray[np.float64]) -> float:
    """Kish's effective number, (sum m)^2 / sum m^2: n for n equal pieces, fewer when a few
    heavy pieces carry the mass."""
    square = float(np.sum(masses**2))
    return float(np.sum(masses)) ** 2 / square if square > 0.0 else 0.0


def noise_cv_pct(masses: NDArray[np.float64], bins: int) -> float | None:
    """Root mean square of the sample CV (percent) of the mass per bin when each piece lands
    in one of ``bins`` bins at random. The bins' masses add up to M, so the sample mean is
    M / K exactly, and E[sum (M_k - M/K)^2] = sum m^2 (K - 1) / K: over K - 1 and (M/K)^2,
    CV^2 = K / n_eff."""
    n_eff = effective_pieces(masses)
    if bins < 2 or n_eff <= 0.0:
        return None
    return math.sqrt(bins / n_eff) * 100.0


@dataclass(frozen=True)
class Series:
    """Time series of the drive and the straw (from torque.txt and energy.txt)."""

    t: NDArray[np.float64]
    torque: NDArray[np.float64]
    power: NDArray[np.float64]
    force: NDArray[np.float64]  # (n, 3) straw on rotor
    e_t: NDArray[np.float64]
    ke_trans: NDArray[np.float64]
    ke_rot: NDArray[np.float64]
    bonds_intact: NDArray[np.float64]
    bonds_broken: NDArray[np.float64]
    vmax: NDArray[np.float64]


def _stats(x: NDArray[np.float64]) -> dict[str, float | None]:
    if x.size == 0:
        return {"mean": None, "peak": None}
    return {"mean": float(x.mean()), "peak": float(x.max())}


def drive_responses(series: Series, loaded_from_s: float | None) -> dict[str, Any]:
    """Torque and power mean (over the loaded period: from the first straw entering) and
    peak; the mean over the whole run too, for a run that never got loaded."""
    loaded = series.t >= (loaded_from_s if loaded_from_s is not None else math.inf)
    force = np.linalg.norm(series.force, axis=1) if series.force.size else np.empty(0)
    tq, pw = _stats(series.torque[loaded]), _stats(series.power[loaded])
    return {
        "torque_mean_nm": tq["mean"],
        "torque_peak_nm": float(series.torque.max()) if series.torque.size else None,
        "power_mean_w": pw["mean"],
        "power_peak_w": float(series.power.max()) if series.power.size else None,
        "torque_mean_whole_run_nm": _stats(series.torque)["mean"],
        "straw_blade_force_mean_n": _stats(force[loaded])["mean"],
        "straw_blade_force_peak_n": _stats(force)["peak"],
        "straw_kinetic_energy_peak_j": (float((series.ke_trans + series.ke_rot).max())
                                        if series.ke_trans.size else None),
    }


def field_passage_s(release_x_max_m: NDArray[np.float64], release_time_s: NDArray[np.float64],
                    *, outlet_x_m: float, forward_speed: float) -> NDArray[np.float64]:
    """When the machine has passed over each straw's field: the field carries a straw's
    footprint backwards at the forward speed from its release, so it is behind the machine
    once its front-most point is behind the outlet plane. From the feed plan, not from where
    the pieces flew: a straw the blades threw early is in the sample as soon as the field it
    stood on is."""
    return np.asarray(release_time_s + (release_x_max_m - outlet_x_m) / forward_speed)


def sampled_straws(passage_s: NDArray[np.float64], end_time_s: float) -> set[int]:
    """Molecule ids (1-based) of the straws in the sampled area at the end of the run."""
    return {int(j) + 1 for j in np.flatnonzero(passage_s < end_time_s)}


def chopping_rate(frags: list[Fragment], straws: set[int], excluded: set[int],
                  qualifying_m: float) -> tuple[float | None, float]:
    """(R1 in percent or None, mass counted) over the fragments of ``straws``."""
    return _rate(*straw_tallies(frags, straws, excluded, qualifying_m))


def _rate(chopped: NDArray[np.float64], counted: NDArray[np.float64]
          ) -> tuple[float | None, float]:
    mass = float(counted.sum())
    return (float(chopped.sum()) / mass * 100.0 if mass > 0 else None), mass


def is_chopped(piece: Fragment, qualifying_m: float) -> bool:
    """NY/T 500: a piece no longer than the qualifying length is chopped (to round-off)."""
    return piece.length_m <= qualifying_m + 1e-12


def straw_tallies(frags: list[Fragment], straws: set[int], excluded: set[int],
                  qualifying_m: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(chopped mass, counted mass) of each of ``straws`` that has counted mass, in straw
    order: R1 is the ratio of their sums."""
    chopped: dict[int, float] = {}
    counted: dict[int, float] = {}
    for j, f in enumerate(frags):
        if f.straw not in straws or j in excluded:
            continue
        counted[f.straw] = counted.get(f.straw, 0.0) + f.mass_kg
        if is_chopped(f, qualifying_m):
            chopped[f.straw] = chopped.get(f.straw, 0.0) + f.mass_kg
    keys = sorted(k for k, m in counted.items() if m > 0.0)
    return (np.array([chopped.get(k, 0.0) for k in keys]), np.array([counted[k] for k in keys]))


def ratio_se_pct(chopped: NDArray[np.float64], counted: NDArray[np.float64]) -> float | None:
    """Standard error (percentage points) of R1 = sum(chopped) / sum(counted) from which
    straws happened to be in the run: the ratio estimator's linearised variance over n
    straws, sum((c - R m)^2) / (n (n - 1) mbar^2).

    Why: R1 of a bench run is decided by the few straws that keep a piece longer than the
    qualifying length (one straw is ~2 % of the sampled mass), so its run-to-run scatter is
    mostly this counting error. Set beside a factor's effect it says whether a run holds
    enough straw to see it; ``None`` below two straws."""
    n = counted.size
    if n < 2 or counted.sum() <= 0.0:
        return None
    r = chopped.sum() / counted.sum()
    resid = chopped - r * counted
    return float(np.sqrt(np.sum(resid**2) / (n * (n - 1))) / counted.mean() * 100.0)


def straw_responses(frags: list[Fragment], disc: Discharge, *, excluded: set[int],
                    sampled: set[int], steady_from_s: float | None, qualifying_m: float,
                    areas: int, width_strips: int, width_m: float, forward_speed: float,
                    end_time_s: float, feed_mass_rate: float) -> dict[str, Any]:
    """R1, R2 and the straw diagnostics."""
    entered = [j for j, f in enumerate(frags) if f.straw in disc.entry_time_s
               and j not in excluded]
    mass_in = sum(frags[j].mass_kg for j in entered)
    on_entered = straw_tallies(frags, set(disc.entry_time_s), excluded, qualifying_m)
    on_sampled = straw_tallies(frags, sampled, excluded, qualifying_m)
    r1_entered, _ = _rate(*on_entered)
    r1_sampled, mass_sampled = _rate(*on_sampled)
    chopped, counted = on_sampled if r1_sampled is not None else on_entered
    exits = [(disc.exit_time_s[j], disc.exit_y_m[j], frags[j]) for j in entered
             if disc.exit_time_s[j] is not None]
    out: dict[str, Any] = {
        "chopping_rate_pct": r1_sampled if r1_sampled is not None else r1_entered,
        "chopping_rate_basis": "sampled_area" if r1_sampled is not None else "entered",
        "chopping_rate_sampled_pct": r1_sampled,
        "chopping_rate_entered_pct": r1_entered,
        "chopping_rate_counting_se_pct": ratio_se_pct(chopped, counted),
        "straws_unchopped": int(np.count_nonzero(chopped < counted * (1.0 - 1e-9))),
        "straws_sampled": len(sampled),
        "straw_mass_sampled_kg": mass_sampled,
        "straw_mass_in_kg": mass_in,
        "straws_entered": len(disc.entry_time_s),
        "straw_mass_discharged_kg": sum(f.mass_kg for _, _, f in exits),
        "fragments": len(entered),
        "fragment_lengths_mm": sorted((round(frags[j].length_m * 1000.0, 2) for j in entered),
                                      reverse=True),
        "fragment_length_histogram": {
            "edges_mm": LENGTH_BIN_EDGES_MM.tolist(),
            "mass_fraction": length_histogram([frags[j] for j in entered],
                                              LENGTH_BIN_EDGES_MM).tolist(),
        },
    }
    out.update(_throwing(exits, areas, width_strips, width_m, forward_speed, end_time_s,
                         steady_from_s))
    residence = [t - disc.entry_time_s[f.straw] for t, _, f in exits if t is not None]
    out["residence_time_mean_s"] = float(np.mean(residence)) if residence else None
    out["residence_time_median_s"] = float(np.median(residence)) if residence else None
    out.update(_blockage(disc, feed_mass_rate, end_time_s))
    return out


def steady_from(passage_s: NDArray[np.float64], end_time_s: float) -> float | None:
    """When the first fed field has passed the machine (its working state from then on), or
    None if that is not within the run."""
    if passage_s.size == 0 or passage_s.min() >= end_time_s:
        return None
    return float(passage_s.min())


def _throwing(exits: list[tuple[float | None, float | None, Fragment]], areas: int,
              strips: int, width_m: float, speed: float, end: float,
              steady_from_s: float | None) -> dict[str, Any]:
    basis = "steady" if steady_from_s is not None else "start_up"
    if steady_from_s is not None:
        exits = [e for e in exits if e[0] is not None and e[0] >= steady_from_s]
    if not exits:
        return {"throwing_cv_pct": None, "throwing_basis": basis,
                "sampling_area_mass_kg": None, "sampling_area_length_m": None,
                "throwing_cv_width_pct": None, "throwing_cv_noise_pct": None,
                "thrown_pieces_effective": 0.0}
    t = np.array([e[0] for e in exits], dtype=float)
    m = np.array([e[2].mass_kg for e in exits])
    y = np.array([e[1] for e in exits], dtype=float)
    start = steady_from_s if steady_from_s is not None else float(t.min())
    span = max(end - start, 1e-12)
    k = np.clip(((t - start) / span * areas).astype(int), 0, areas - 1)
    per_area = np.bincount(k, weights=m, minlength=areas).astype(float)
    s = np.clip((y / width_m * strips).astype(int), 0, strips - 1)
    per_strip = np.bincount(s, weights=m, minlength=strips).astype(float)
    return {
        "throwing_cv_pct": cv_pct(per_area),
        "throwing_basis": basis,
        "throwing_cv_noise_pct": noise_cv_pct(m, areas),
        "thrown_pieces_effective": effective_pieces(m),
        "sampling_area_mass_kg": per_area.tolist(),
        "sampling_area_length_m": span * speed / areas,
        "discharge_window_s": [start, end],
        "throwing_cv_width_pct": cv_pct(per_strip),
        "width_strip_mass_kg": per_strip.tolist(),
    }


def _blockage(disc: Discharge, feed_mass_rate: float, end: float) -> dict[str, Any]:
    if not disc.entry_time_s or disc.frame_times_s.size < 4:
        return {"retained_growth_kg_s": None, "blockage": None}
    start = min(disc.entry_time_s.values())
    half = start + 0.5 * (end - start)
    mask = disc.frame_times_s >= half
    if mask.sum() < 3:
        return {"retained_growth_kg_s": None, "blockage": None}
    slope = float(np.polyfit(disc.frame_times_s[mask], disc.retained_kg[mask], 1)[0])
    return {"retained_growth_kg_s": slope,
            "retained_final_kg": float(disc.retained_kg[-1]),
            "blockage": bool(slope > BLOCKAGE_SLOPE_FRACTION * feed_mass_rate)}
