"""Does taking straw out of the run change how the responses are read? A replay, no chaos.

A run with ``discharged_straw: removed`` takes a different chaotic path from the same seed
kept, so comparing the two mixes the lever's accounting with chance. This replays the
removal on a *kept* run's own output instead: at each of the deck's removal steps the
spheres the region would take (``removal_bounds``) leave the dump frames from then on, and
the bond events they would no longer have are dropped; then the same post-processing reads
both. What differs is only what the removal loses from the record.

Usage: python -m bench.removal_replay RUN_DIR [RUN_DIR ...] [--out FILE]
(each RUN_DIR a kept run of ``bench.dem --levers`` with its dump/ and lever_row.json)
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.dem import RESPONSE_KEYS, lever_settings, with_fidelity  # noqa: E402
from solver.dem.model.deck import (  # noqa: E402
    BREAKS_FILE,
    DUMP_FILE,
    ENERGY_FILE,
    FINAL_DUMP,
    TORQUE_FILE,
    removal_bounds,
    removal_steps,
)
from solver.dem.model.plan import plan_run  # noqa: E402
from solver.dem.model.prepare import prepare_run  # noqa: E402
from solver.dem.model.spec import parse_spec  # noqa: E402
from solver.dem.post.analyse import analyse  # noqa: E402
from solver.dem.post.readers import Frame, read_dump  # noqa: E402


def _write_dump(path: Path, frames: list[Frame], box: Any) -> None:
    out = []
    for f in frames:
        out += ["ITEM: TIMESTEP", str(f.step), "ITEM: NUMBER OF ATOMS", str(f.ids.size),
                "ITEM: BOX BOUNDS ff pp ff",
                *(f"{box.lo[i]:.9g} {box.hi[i]:.9g}" for i in range(3)),
                "ITEM: ATOMS id mol x y z vx vy vz"]
        out += [f"{i} {m} {p[0]:.9g} {p[1]:.9g} {p[2]:.9g} {v[0]:.9g} {v[1]:.9g} {v[2]:.9g}"
                for i, m, p, v in zip(f.ids, f.mol, f.pos, f.vel, strict=True)]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(out) + "\n")


def _without(f: Frame, gone_at: dict[int, int]) -> Frame:
    """The frame less the spheres deleted before it (a sphere deleted at step s is in the
    dump of step s, written before the deletion, and in no later one)."""
    ok = np.array([gone_at.get(i, f.step) >= f.step for i in f.ids.tolist()], dtype=bool)
    return Frame(step=f.step, ids=f.ids[ok], mol=f.mol[ok], pos=f.pos[ok], vel=f.vel[ok])


def replay(run_dir: Path, work: Path) -> dict[str, Any]:
    """Responses of the kept run ``run_dir`` as read, and as read had the removal lever
    taken its straw out (same trajectory)."""
    row = json.loads((run_dir / "lever_row.json").read_text())
    spec = parse_spec(json.loads((run_dir / "spec.json").read_text()))
    kept = with_fidelity(plan_run(spec), **lever_settings(row["lever"], spec.fidelity))
    removed = replace(kept, fidelity=kept.fidelity.model_copy(
        update={"discharged_straw": "removed"}))
    out: dict[str, Any] = {"run": str(run_dir), "seed": row["seed"]}
    for name, plan in (("kept", kept), ("replayed", removed)):
        target = work / f"{run_dir.name}-{name}"
        prep = prepare_run(spec, target, plan=kept)  # kept deck: the run's own files
        for series in (TORQUE_FILE, ENERGY_FILE):
            shutil.copy(run_dir / series, target / series)
        frames = read_dump(run_dir / DUMP_FILE)
        final = read_dump(run_dir / FINAL_DUMP)
        lines = (run_dir / BREAKS_FILE).read_text().splitlines()
        if name == "replayed":
            x, z = removal_bounds(plan, prep.geometry.outlet.plane_x_m)
            steps = removal_steps(plan)
            gone_at: dict[int, int] = {}
            by_step = {f.step: f for f in frames}
            for step in steps:
                at = by_step[step]
                take = at.ids[(at.pos[:, 0] < x) & (at.pos[:, 2] < z)]
                for i in take.tolist():
                    gone_at.setdefault(i, step)

            frames = [_without(f, gone_at) for f in frames]
            final = [_without(f, gone_at) for f in final]
            kept_lines = []
            for ln in lines:
                w = ln.split()
                if ln.startswith("#") or not w:
                    kept_lines.append(ln)
                    continue
                step, a, b = int(w[0]), int(w[2]), int(w[3])
                if any(i in gone_at and gone_at[i] < step for i in (a, b)):
                    continue  # the sphere was out of the run by then
                kept_lines.append(ln)
            out["spheres_taken"] = len(gone_at)
            out["breaks_dropped"] = len(lines) - len(kept_lines)
            lines = kept_lines
        _write_dump(target / DUMP_FILE, frames, prep.box)
        _write_dump(target / FINAL_DUMP, final, prep.box)
        (target / BREAKS_FILE).write_text("\n".join(lines) + "\n")
        r = analyse(prep)
        out[name] = {k: r.get(k) for k in RESPONSE_KEYS}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("runs", type=Path, nargs="+")
    ap.add_argument("--work", type=Path, default=Path("/tmp/demdoe-removal-replay"))
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" /
                    "removal_replay.json")
    args = ap.parse_args()
    rows = [replay(r, args.work) for r in args.runs]
    for r in rows:
        print(f"seed {r['seed']}: spheres taken {r['spheres_taken']}, breaks dropped "
              f"{r['breaks_dropped']}")
        for k in RESPONSE_KEYS:
            a, b = r["kept"].get(k), r["replayed"].get(k)
            if a is not None and b is not None and a != b:
                print(f"  {k}: kept {a:.6g}, replayed {b:.6g}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(rows, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
