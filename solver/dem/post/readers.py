"""Readers for what a LIGGGHTS run leaves behind: dumps, ave/time files, break events.

They read our own decks' files only, whose columns we chose (solver/dem/model/deck.py), so
they check the header and fail loudly (SimulationError) instead of guessing: a silently
misread column would turn into a wrong chopping rate.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from solver.errors import SimulationError

DUMP_COLUMNS = ("id", "mol", "x", "y", "z", "vx", "vy", "vz")


@dataclass(frozen=True)
class Frame:
    """One dump frame, atoms sorted by id."""

    step: int
    ids: NDArray[np.int64]
    mol: NDArray[np.int64]
    pos: NDArray[np.float64]  # (n, 3)
    vel: NDArray[np.float64]  # (n, 3)


def _bad(path: Path, why: str) -> SimulationError:
    return SimulationError(f"cannot read {path.name}: {why}", field="post", retryable=False)


def read_dump(path: Path) -> list[Frame]:
    """All frames of a ``dump custom`` file with the columns :data:`DUMP_COLUMNS`."""
    if not path.is_file():
        raise _bad(path, "missing")
    lines = path.read_text().splitlines()
    frames: list[Frame] = []
    i = 0
    while i < len(lines):
        if lines[i].strip() != "ITEM: TIMESTEP":
            raise _bad(path, f"line {i + 1}: expected ITEM: TIMESTEP")
        step = int(lines[i + 1])
        n = int(lines[i + 3])
        header = lines[i + 8].split()[2:]
        if tuple(header) != DUMP_COLUMNS:
            raise _bad(path, f"columns {header}, expected {list(DUMP_COLUMNS)}")
        body = lines[i + 9:i + 9 + n]
        try:
            data = np.array(" ".join(body).split(), dtype=float).reshape(n, len(DUMP_COLUMNS))
        except ValueError:
            raise _bad(path, f"frame at step {step}: {n} rows of {len(DUMP_COLUMNS)} "
                       "numbers expected") from None
        order = np.argsort(data[:, 0], kind="stable")
        data = data[order]
        frames.append(Frame(step=step, ids=data[:, 0].astype(np.int64),
                            mol=data[:, 1].astype(np.int64), pos=data[:, 2:5],
                            vel=data[:, 5:8]))
        i += 9 + n
    return frames


def read_ave_time(path: Path, columns: int) -> NDArray[np.float64]:
    """Rows of a ``fix ave/time`` file (step then ``columns`` values), comments skipped."""
    if not path.is_file():
        raise _bad(path, "missing")
    rows = [line.split() for line in path.read_text().splitlines()
            if line.strip() and not line.startswith("#")]
    if not rows:
        return np.empty((0, columns + 1))
    if any(len(r) != columns + 1 for r in rows):
        raise _bad(path, f"expected {columns + 1} columns per row")
    return np.array(rows, dtype=float)


@dataclass(frozen=True)
class BondBreak:
    step: int
    time_s: float
    tag1: int
    tag2: int
    mode: str
    x_m: float = 0.0  # where the bond was when it broke (its first atom)
    z_m: float = 0.0


def read_breaks(path: Path) -> list[BondBreak]:
    """The bond style's events file: ``step time tag1 tag2 x y z mode sigma tau``.

    On several MPI ranks each rank writes its own breaks, rank r > 0 to ``<path>.<r>``;
    all are read, in step order."""
    ranks = [p for p in path.parent.glob(path.name + ".*") if p.suffix[1:].isdigit()]
    out: list[BondBreak] = []
    for part in [path, *ranks]:
        if not part.is_file():
            continue
        for line in part.read_text().splitlines():
            if not line.strip() or line.startswith("#"):
                continue
            w = line.split()
            if len(w) != 10:
                raise _bad(part, f"expected 10 fields, got {len(w)}: {line!r}")
            out.append(BondBreak(step=int(w[0]), time_s=float(w[1]), tag1=int(w[2]),
                                 tag2=int(w[3]), mode=w[7], x_m=float(w[4]),
                                 z_m=float(w[6])))
    out.sort(key=lambda b: (b.step, b.tag1, b.tag2))
    return out
