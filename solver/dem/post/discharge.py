"""When straw entered the chamber, when each fragment left it, how much stayed inside.

From the trajectory dumps: a straw *entered* at the first frame where any of its spheres is
behind the front lip (x below the lip); a final fragment *left* at the first frame where
its centre of mass is behind the outlet plane. Fragments are those at the end of the run
(break events after leaving the outlet, on landing, do not move a crossing much: the
pieces are together until then). The retained mass is the mass of entered, not yet
discharged straw between the lip and the outlet plane: it is what grows without bound
when the chamber blocks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from solver.dem.post.fragments import Fragment
from solver.dem.post.readers import Frame


@dataclass(frozen=True)
class Discharge:
    frame_times_s: NDArray[np.float64]
    entry_time_s: dict[int, float]  # straw -> time
    exit_time_s: list[float | None]  # per fragment, None = still inside
    exit_y_m: list[float | None]  # per fragment, at its crossing (wrapped into the slice)
    retained_kg: NDArray[np.float64]  # per frame
    discharged_kg: NDArray[np.float64]  # per frame, cumulative


def _sums(label: NDArray[np.int64], values: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    """Per-label sums of ``values`` (labels 0..n-1)."""
    return np.asarray(np.bincount(label, weights=values, minlength=n), dtype=float)


def _circular_mean_y(sin_sum: NDArray[np.float64], cos_sum: NDArray[np.float64],
                     mean_y: NDArray[np.float64], width: float | None) -> NDArray[np.float64]:
    """Mean y of each fragment's spheres; on a periodic slice the circular mean (a piece
    across the seam is not in the middle of the slice)."""
    if width is None:
        return mean_y
    mean = np.arctan2(sin_sum, cos_sum)
    return np.asarray(np.mod(mean / (2.0 * np.pi) * width, width))


def track(frames: list[Frame], frags: list[Fragment], spheres_per_straw: int,
          time_step_s: float, lip_x: float, outlet_x: float, width: float | None,
          excluded: set[int]) -> Discharge:
    """Entry and exit times and the chamber's hold-up, frame by frame.

    ``excluded`` are fragment indices not counted as straw in the machine (rooted stubble).
    Per frame, every sphere is labelled with its fragment and the fragments' mean positions
    come from one weighted bincount (a few hundred frames of thousands of spheres: a loop
    over fragments here took longer than the run's LIGGGHTS time).
    """
    times = np.array([f.step * time_step_s for f in frames])
    n_frag = len(frags)
    # the fragments partition every straw's spheres, so they hold every id a frame can have
    max_id = max((f.straw * spheres_per_straw for f in frags), default=0)
    label = np.full(max_id + 1, -1, dtype=np.int64)
    for j, frag in enumerate(frags):
        if j not in excluded:
            label[frag.atom_ids(spheres_per_straw)] = j
    mass = np.array([f.mass_kg for f in frags], dtype=float)
    straw_of = np.array([f.straw for f in frags], dtype=np.int64)
    entry: dict[int, float] = {}
    exit_t = np.full(n_frag, np.nan)
    exit_y = np.full(n_frag, np.nan)
    retained = np.zeros(len(frames))
    discharged = np.zeros(len(frames))
    for k, frame in enumerate(frames):
        for mol in np.unique(frame.mol[frame.pos[:, 0] < lip_x]):
            entry.setdefault(int(mol), float(times[k]))
        lab = label[frame.ids]
        keep = lab >= 0
        lab = lab[keep]
        pos = frame.pos[keep]
        count = np.bincount(lab, minlength=n_frag)
        present = count > 0
        safe = np.maximum(count, 1)
        x = _sums(lab, pos[:, 0], n_frag) / safe
        leaving = present & np.isnan(exit_t) & (x < outlet_x)
        if leaving.any():
            y = pos[:, 1]
            ang = 2.0 * np.pi * y / width if width is not None else y
            ys = _circular_mean_y(_sums(lab, np.sin(ang), n_frag), _sums(lab, np.cos(ang), n_frag),
                                  _sums(lab, y, n_frag) / safe, width)
            exit_t[leaving] = times[k]
            exit_y[leaving] = ys[leaving]
        # once out, out: a piece taken out of the run behind the machine stays discharged
        gone = ~np.isnan(exit_t)
        entered = np.isin(straw_of, np.fromiter(entry, dtype=np.int64, count=len(entry)))
        inside = present & np.isnan(exit_t) & entered & (x >= outlet_x)
        discharged[k] = mass[gone].sum()
        retained[k] = mass[inside].sum()
    return Discharge(frame_times_s=times, entry_time_s=entry,
                     exit_time_s=[None if np.isnan(t) else float(t) for t in exit_t],
                     exit_y_m=[None if np.isnan(y) else float(y) for y in exit_y],
                     retained_kg=retained, discharged_kg=discharged)
