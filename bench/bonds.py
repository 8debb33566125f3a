"""What do our parallel bonds cost? Particle-steps per second of a straw heap, bonded vs not.

One run on this machine: the same spheres (straws of the study's straw, coarse r 3.3 mm and
the study's r 0.55 mm) dropped as a loose crossed stack onto a floor, integrated for the same
number of steps with the same step and contact model:

* ``bonded``: our binary, ``atom_style hybrid granular bond``, ``bond_style parallel``,
  the calibration decks' header (no spatial sort of atoms: each straw's spheres stay in
  chain order, which the bond style's four-bond blocks load as rows);
* ``unbonded``: our binary, ``atom_style granular``, no bonds (the engine's own cost;
  LIGGGHTS' default sort, which timed the same as none here);
* ``stock``: Debian's ``liggghts`` 3.8.0 (if installed), ``atom_style granular``.

Contact radius = geometric radius here and chain spacing >= 2 r, so neighbours in a straw do
not overlap at rest and no deck needs ``exclude molecule``: ``bonded`` and ``unbonded`` have
the same neighbour settings, so the same pair list (LIGGGHTS' "Total # of neighbors") and
the same contacts (``compute contact/atom``, mean of 10 samples), and the ratio is the bonds'
own cost. (Excluding bonded neighbours in one deck only, as an earlier version of this bench
did, drops two neighbours per sphere from the bonded pair loop and flatters the bonds.)
``bonded_excl`` is the bonded deck as the device decks run it (``neigh_modify exclude
molecule all``), for information; it has fewer pairs than the others by construction.
Every deck starts with the same small seeded random velocities and spins (a few mm/s):
without them all spheres of a straw in this regular stack feel the same forces, the straws
move as rigid bodies and the bonds never carry a load, which would time a bond style with
nothing to do.
Particle-steps/s = atoms x steps / loop time (LIGGGHTS' own "Loop time"). Every deck runs
``--repeats`` times, the decks taking turns, and the fastest run of each counts: on a shared
machine noise only ever adds time (the same unbonded deck has been seen 30 % apart within
one run), so the minimum is the estimate of the deck's own cost, and the table shows the
spread (slowest / fastest) beside it.
Target (issue 3): bonds cost at most 25 % more per particle-step (ratio <= 1.25).

Usage: python -m bench.bonds [--steps 4000] [--repeats 5] [--out bench/results/bonds.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import re
import shutil
import sys
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from solver.dem.binary import liggghts_binary  # noqa: E402
from solver.dem.calibration import deckparts as dp  # noqa: E402
from solver.dem.materials import DemParameters  # noqa: E402
from solver.dem.runner import run_liggghts  # noqa: E402
from solver.dem.straw import StrawChain, build_chain, study_target  # noqa: E402
from solver.dem.timestep import chain_time_steps  # noqa: E402

SIZES = {"coarse": (3.3e-3, 100), "study": (0.55e-3, 20)}  # radius, straws
_PART = re.compile(r"^(Pair|Bond|Neigh|Comm|Outpt|Other)\s+time \(%\) = ([0-9.eE+-]+)",
                   re.MULTILINE)
_NEIGH = re.compile(r"^Total # of neighbors = (\d+)", re.MULTILINE)
_LOOP = re.compile(r"^Loop time of ([0-9.eE+-]+) on \d+ procs.* for (\d+) steps with (\d+) "
                   "atoms", re.MULTILINE)


def heap_straw(size: str) -> tuple[StrawChain, float]:
    """The size's straw chain (neighbours just apart: no overlap at rest) and the heap's time
    step, half the recommended one; every deck of the bench, and tests of its heap, use it."""
    radius = SIZES[size][0]
    chain = build_chain(study_target(DemParameters()), radius, radius)
    chain = replace(chain, spacing=max(chain.spacing, 2.0 * radius * 1.001))
    return chain, 0.5 * chain_time_steps(chain, DemParameters(), 1.0).recommended


def _stack(chain: StrawChain, straws: int) -> list[np.ndarray]:
    """Crossed layers of straws, each resting on the one below (a heap's contact density from
    the first step, not a free fall through empty space, which would flatter the engine)."""
    d = 2.0 * chain.contact_radius * 0.999
    per_layer = max(1, int(0.2 / d))
    out = []
    for s in range(straws):
        layer, k = divmod(s, per_layer)
        z = chain.contact_radius + layer * d
        off = (k - per_layer / 2) * d
        if layer % 2:
            out.append(chain.positions((off, -chain.length / 2, z), (0, 1, 0)))
        else:
            out.append(chain.positions((-chain.length / 2, off, z), (1, 0, 0)))
    return out


def _write_granular_data(path: Path, chain: StrawChain, pieces: list[np.ndarray],
                         box: dp.Box) -> None:
    # atom_style granular: id type diameter density x y z
    atoms = [f"{i} 1 {2 * chain.contact_radius:.9g} {chain.density():.9g} "
             f"{x:.9g} {y:.9g} {z:.9g}"
             for i, (x, y, z) in enumerate(np.vstack(pieces), start=1)]
    lines = ["bench", "", f"{len(atoms)} atoms", "3 atom types", "",
             f"{box.lo[0]} {box.hi[0]} xlo xhi", f"{box.lo[1]} {box.hi[1]} ylo yhi",
             f"{box.lo[2]} {box.hi[2]} zlo zhi", "", "Atoms", "", *atoms]
    path.write_text("\n".join(lines) + "\n")


_NO_EXCLUDE = "neigh_modify    delay 0"
THERMO_ROWS = 10
JITTER = 0.01
"""Random velocity scale as a fraction of sqrt(g d) (a few mm/s), spins that over r."""
JITTER_SEED = 20240


def _thermo_rows(log: str, loop_start: int) -> list[dict[str, float]]:
    """The thermo rows of the run that ends at "Loop time", by their column names."""
    lines = log[:loop_start].splitlines()
    head = next(i for i in range(len(lines) - 1, -1, -1) if lines[i].split()[:1] == ["Step"])
    names = lines[head].split()
    rows = [ln.split() for ln in lines[head + 1:] if len(ln.split()) == len(names)]
    # LIGGGHTS heads compute columns without the "c_" of the thermo_style keyword
    names = [k if k.startswith("c_") or k in ("Step", "Atoms") else f"c_{k}" for k in names]
    return [{k: float(v) for k, v in zip(names, row, strict=True)} for row in rows]


def _append_velocities(path: Path, chain: StrawChain, count: int) -> None:
    """Small seeded random velocities and spins, the same in every deck (both atom styles
    read ``id vx vy vz wx wy wz``). Without them every sphere of a straw feels the same
    contact forces in this regular stack, the straws move as rigid bodies, and the bonds
    never carry a load (their stored loads stay exactly zero): that would time a bond
    style with nothing to do."""
    rng = np.random.default_rng(JITTER_SEED)
    scale = JITTER * float(np.sqrt(dp.GRAVITY * 2.0 * chain.contact_radius))
    vel = rng.normal(0.0, scale, (count, 3))
    spin = rng.normal(0.0, scale / chain.contact_radius, (count, 3))
    rows = [f"{i} " + " ".join(f"{c:.9g}" for c in (*v, *w))
            for i, (v, w) in enumerate(zip(vel, spin, strict=True), start=1)]
    with path.open("a", encoding="ascii") as out:
        out.write("\nVelocities\n\n" + "\n".join(rows) + "\n")


def deck(kind: str, chain: StrawChain, straws: int, steps: int, dt: float,
         work: Path) -> Path:
    pieces = _stack(chain, straws)
    top = float(max(p[:, 2].max() for p in pieces)) + 0.02
    half = chain.length / 2 + 0.12
    box = dp.Box((-half, -half, -0.005), (half, half, top))
    params = DemParameters()
    skin = 0.5 * chain.contact_radius
    if kind in ("bonded", "bonded_excl"):
        dp.write_data(work / dp.DATA_FILE, chain, pieces, box)
        head = dp.header(dp.DATA_FILE, dt, skin, piece_spheres=chain.sphere_count)
        if kind == "bonded":   # the unbonded decks' neighbour settings: no exclusion
            head = [_NO_EXCLUDE if line.startswith("neigh_modify") else line for line in head]
        contact = dp.contact(params, chain)
        counts = "c_ncontact c_bonds[1] c_bonds[2]"
    else:
        _write_granular_data(work / dp.DATA_FILE, chain, pieces, box)
        head = ["units si", "soft_particles yes", "hard_particles yes", "atom_style granular",
                "atom_modify map array", "boundary f f f", "newton off",
                "communicate single vel yes", f"read_data {dp.DATA_FILE}",
                f"neighbor {skin:.9g} bin", "neigh_modify delay 0", f"timestep {dt:.9g}"]
        contact = [line for line in dp.contact(params, chain)
                   if not line.startswith(("bond_", "compute bonds"))]
        counts = "c_ncontact"
    _append_velocities(work / dp.DATA_FILE, chain, sum(len(p) for p in pieces))
    if not any(line.startswith("neigh_modify") for line in head):
        raise RuntimeError("bench deck without neigh_modify")
    lines = [*head, *contact,
             f"fix floor all wall/gran {dp.wall_model()} primitive type 2 zplane 0.0",
             *[f"fix w{i} all wall/gran {dp.wall_model()} primitive type 2 {k} {p:.9g}"
               for i, (k, p) in enumerate((("xplane", -half + 0.01), ("xplane", half - 0.01),
                                           ("yplane", -half + 0.01), ("yplane", half - 0.01)))],
             "fix integr all nve/sphere", "fix grav all gravity 9.81 vector 0 0 -1",
             # contacts (overlapping pairs) a few times per run, the same work in every
             # deck; no thermo keyword asks for energy or virial
             "compute contacts all contact/atom",
             "compute ncontact all reduce sum c_contacts",
             f"thermo_style custom step atoms {counts}",
             f"thermo {max(1, steps // THERMO_ROWS)}", f"run {steps}"]
    path = work / f"in.{kind}"
    path.write_text("\n".join(lines) + "\n")
    return path


def measure(kind: str, size: str, steps: int, work: Path, repeat: int = 0) -> dict[str, Any]:
    straws = SIZES[size][1]
    chain, dt = heap_straw(size)
    run_dir = work / f"{size}_{kind}_{repeat}"
    run_dir.mkdir(parents=True)
    path = deck(kind, chain, straws, steps, dt, run_dir)
    binary = Path(shutil.which("liggghts") or "") if kind == "stock" else liggghts_binary()
    run_liggghts(path, run_dir, timeout_s=1800, binary=binary)
    m = _LOOP.search((run_dir / "log.liggghts").read_text())
    if m is None:
        raise RuntimeError(f"no loop time in {run_dir}")
    loop, n_steps, atoms = float(m.group(1)), int(m.group(2)), int(m.group(3))
    log = (run_dir / "log.liggghts").read_text()
    parts = {k.lower(): float(v) for k, v in _PART.findall(log[m.end():])}
    neigh = _NEIGH.search(log, m.end())
    thermo = _thermo_rows(log, m.start())
    last = thermo[-1]
    return {"size": size, "kind": kind, "atoms": atoms, "steps": n_steps, "time_step_s": dt,
            "loop_s": loop, "particle_steps_per_s": atoms * n_steps / loop,
            "breakdown_s": parts, "neighbors": int(neigh.group(1)) if neigh else None,
            "contacts_mean": float(np.mean([t["c_ncontact"] for t in thermo])),
            "contacts_end": last.get("c_ncontact"), "bonds_intact_end": last.get("c_bonds[1]"),
            "bonds_broken_end": last.get("c_bonds[2]")}


_V3 = {"avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "abm", "movbe", "xsave"}


def machine() -> dict[str, Any]:
    """The CPU the ratios were measured on, and which copy of the bond loop it runs (the
    one with four-bond blocks where ``__builtin_cpu_supports("x86-64-v3")``, which these
    flags decide, else one bond at a time; there is no AVX-512 copy, so a v4 CPU runs the
    v3 one). Why: the ratio is the bonds' cost against
    the engine's, and both move differently from one CPU to another (coarse 1.37-1.41 on
    AMD EPYCs, 1.55-1.74 on an Intel Xeon)."""
    model, flags = platform.processor() or platform.machine(), set[str]()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        for line in cpuinfo.read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "model name" and model in ("", platform.machine()):
                model = value.strip()
            elif key.strip() == "flags" and not flags:
                flags = set(value.split())
    clone = "x86-64-v3" if flags >= _V3 else "baseline (no blocks)"
    return {"cpu": model, "bond_kernel_clone": clone if flags else "unknown",
            "platform": platform.platform()}


def _n(value: float | None) -> str:
    return "-" if value is None else f"{value:.0f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--repeats", type=int, default=5, help="runs per deck (fastest counts)")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "bonds.json")
    args = ap.parse_args(argv)
    kinds = ["bonded", "unbonded", "bonded_excl"] + (["stock"] if shutil.which("liggghts")
                                                     else [])
    if args.repeats < 1:
        ap.error("--repeats must be at least 1")
    runs: dict[tuple[str, str], list[dict[str, Any]]] = {}
    with tempfile.TemporaryDirectory(prefix="demdoe-bonds-") as tmp:
        for repeat in range(args.repeats):
            for size in SIZES:
                for kind in kinds:
                    runs.setdefault((size, kind), []).append(
                        measure(kind, size, args.steps, Path(tmp), repeat))
    rows: list[dict[str, Any]] = []
    for tries in runs.values():
        best = min(tries, key=lambda r: r["loop_s"])
        rows.append({**best, "repeats": len(tries), "loop_s_all": [r["loop_s"] for r in tries],
                     "spread": max(r["loop_s"] for r in tries) / best["loop_s"]})
    summary = {}
    host = machine()
    print(f"cpu: {host['cpu']} (bond loop clone {host['bond_kernel_clone']})")
    print(f"{'size':7s} {'kind':11s} {'atoms':>6s} {'steps':>6s} {'loop s':>8s} {'spread':>6s} "
          f"{'p-steps/s':>11s} {'cost vs unbonded':>17s} {'neighbors':>9s} {'contacts':>8s} "
          f"{'bonds':>5s}  pair/bond/neigh/other s")
    for size in SIZES:
        base = next(r for r in rows if r["size"] == size and r["kind"] == "unbonded")
        for r in (r for r in rows if r["size"] == size):
            r["cost_ratio_vs_unbonded"] = base["particle_steps_per_s"] / r["particle_steps_per_s"]
            print(f"{size:7s} {r['kind']:11s} {r['atoms']:6d} {r['steps']:6d} "
                  f"{r['loop_s']:8.3f} {r['spread']:6.2f} {r['particle_steps_per_s']:11.4g} "
                  f"{r['cost_ratio_vs_unbonded']:17.3f} {_n(r['neighbors']):>9s} "
                  f"{_n(r['contacts_mean']):>8s} {_n(r['bonds_intact_end']):>5s}  " + "/".join(
                      f"{r['breakdown_s'].get(k, 0.0):.2f}" for k in ("pair", "bond", "neigh",
                                                                     "other")))
        bonded = next(r for r in rows if r["size"] == size and r["kind"] == "bonded")
        excl = next(r for r in rows if r["size"] == size and r["kind"] == "bonded_excl")
        bond_s = bonded["breakdown_s"].get("bond", 0.0)
        summary[size] = {"bond_cost_ratio": bonded["cost_ratio_vs_unbonded"],
                         "bond_ns_per_bond_step": 1e9 * bond_s / (
                             bonded["steps"] * (bonded["bonds_intact_end"] or 1)),
                         "device_style_exclude_ratio": excl["cost_ratio_vs_unbonded"],
                         "target_ratio": 1.25,
                         "meets_target": bonded["cost_ratio_vs_unbonded"] <= 1.25}
    for size, sm in summary.items():
        print(f"{size}: bonded / unbonded {sm['bond_cost_ratio']:.3f} (target <= 1.25: "
              f"{'met' if sm['meets_target'] else 'not met'}), bond time "
              f"{sm['bond_ns_per_bond_step']:.1f} ns per bond-step")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    doc = {"machine": host, "rows": rows, "summary": summary}
    args.out.write_text(json.dumps(doc, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
