"""Do MPI ranks that poll or ranks that yield finish a run sooner, alone and beside other work?

OpenMPI's ranks poll for messages unless the node is oversubscribed by MPI's own count, and
other processes on the node are not in that count (solver.dem.parallel.yield_when_idle). This
times the same 2-rank smoke run with ``DEMDOE_MPI_YIELD=off`` and ``on``, on the machine as
it is and beside ``--busy`` processes that only spin (what another pytest worker or another
Celery run is to the ranks), alternating the two policies ``--repeats`` times, and prints
the median wall time of each with the ratio off/on measured in the same run.

Usage: python -m bench.mpi_yield [--busy 1] [--repeats 3] [--simulated-time 0.15]
                                 [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from solver.dem.model.spec import RunSpec  # noqa: E402
from solver.dem.parallel import YIELD_ENV  # noqa: E402
from solver.dem.simulate import simulate  # noqa: E402

POLICIES = ("off", "on")


def _spinners(n: int) -> list[subprocess.Popen[bytes]]:
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]


def _one_run(spec: RunSpec, policy: str) -> tuple[float, list[str]]:
    """Wall time of one run with the policy forced, and the launcher it ran with."""
    os.environ[YIELD_ENV] = policy
    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        result = simulate(spec, Path(d))
        wall = time.perf_counter() - t
    if result.status != "completed":
        raise SystemExit(f"the {policy} run did not complete: {result.status}")
    return wall, list(result.document["parallel"]["launcher"])


def measure(simulated_time_s: float, busy: int, repeats: int) -> list[dict[str, Any]]:
    """One row per (busy processes, policy): every wall time, their median and the launcher."""
    spec = RunSpec(rotor_speed_rpm=2000, forward_speed_m_s=1.0, clearance_cm=10,
                   fidelity="smoke", seed=1, dumps="none", cores=2,
                   simulated_time_s=simulated_time_s)
    rows: list[dict[str, Any]] = []
    saved = os.environ.get(YIELD_ENV)
    try:
        for others in sorted({0, busy}):
            procs = _spinners(others)
            try:
                walls: dict[str, list[float]] = {p: [] for p in POLICIES}
                launchers: dict[str, list[str]] = {}
                for _ in range(repeats):  # alternating, so that drift hits both alike
                    for policy in POLICIES:
                        wall, launchers[policy] = _one_run(spec, policy)
                        walls[policy].append(wall)
            finally:
                for p in procs:
                    p.kill()
                    p.wait()
            for policy in POLICIES:
                rows.append({"busy_processes": others, "policy": policy,
                             "wall_s": walls[policy],
                             "median_s": statistics.median(walls[policy]),
                             "launcher": launchers[policy]})
    finally:
        if saved is None:
            os.environ.pop(YIELD_ENV, None)
        else:
            os.environ[YIELD_ENV] = saved
    return rows


def table(rows: list[dict[str, Any]]) -> str:
    median = {(r["busy_processes"], r["policy"]): r["median_s"] for r in rows}
    lines = [f"{'busy':>4}  {'poll (off) s':>12}  {'yield (on) s':>12}  {'off/on':>6}"]
    for others in sorted({r["busy_processes"] for r in rows}):
        off, on = median[(others, "off")], median[(others, "on")]
        lines.append(f"{others:>4}  {off:>12.1f}  {on:>12.1f}  {off / on:>6.2f}")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--busy", type=int, default=1, help="spinning processes beside the run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--simulated-time", type=float, default=0.15, dest="simulated_time")
    ap.add_argument("--out", type=Path, default=None, help="write the rows as JSON here")
    args = ap.parse_args()
    if args.busy < 0 or args.repeats < 1 or args.simulated_time <= 0:
        print("mpi_yield: --busy >= 0, --repeats >= 1 and --simulated-time > 0",
              file=sys.stderr)
        return 2
    rows = measure(args.simulated_time, args.busy, args.repeats)
    print(table(rows))
    doc = {"cpus": len(os.sched_getaffinity(0)), "simulated_time_s": args.simulated_time,
           "repeats": args.repeats, "rows": rows}
    if args.out:
        args.out.write_text(json.dumps(doc, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
