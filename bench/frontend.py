"""Dashboard benchmark: bundle sizes, first paint on localhost, a list of 1,000 studies.

1. gzip size of what the first page loads (index.html, the entry script and its CSS, the
   modules it preloads) and of the lazy chunks (the study pages; Plotly's);
2. ``demdoe serve`` on a throwaway SQLite database holding ``--studies`` studies, opened in
   Debian's chromium by frontend/bench/page.mjs: first contentful paint, time until the
   whole list is listed, rows in the DOM at every step of a scroll (virtualised: bounded
   whatever the number of studies), and what scrolling the list down costs per frame at each
   ``--speeds`` (px a frame: 300, a fling; 100, about a wheel notch a frame) against two
   controls in the same run, as many frames each on the same page: the list filtered to 100
   studies scrolled at the same speed (the cost of a frame should not grow with the list),
   and the page idle (what the machine's load alone does to a frame). Each is measured as
   frame intervals (p50, p95, frames over 16.7 / 33.3 / 50 ms), long tasks, and the renderer
   main thread's CPU, script, style and layout time and layout count (Chromium's counters;
   CPU time is what a loaded machine's wait for a core does not inflate, so it says whether
   the list itself is heavy against the 16.7 ms a frame has at 60 Hz).
3. ``--against DIST``: another build of the dashboard (e.g. ``frontend/dist`` of the commit
   before a change, copied aside) served by a second server of the same studies; every round
   measures both builds, in alternating order, and the table gives this build's figures over
   that one's: a change's before and after from one run, at one load.
Prints a table and writes JSON (``--out``). Usage: python -m bench.frontend [--rounds 3]
[--speeds 300,100] [--against DIST]. Needs the build and the npm packages (bash
scripts/frontend.sh --dev).
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx

from store.db import session_scope
from store.keys import create_key
from store.migrate import upgrade
from store.tables import Study

ROOT = Path(__file__).resolve().parents[1]
FRONTEND = ROOT / "frontend"
DIST = FRONTEND / "dist"


def gz(path: Path) -> int:
    return len(gzip.compress(path.read_bytes(), compresslevel=9))


def bundle_sizes() -> dict[str, Any]:
    """Gzip bytes of the first page's files and of each lazily loaded chunk."""
    index = (DIST / "index.html").read_text()
    first = ["index.html", *re.findall(r'(?:src|href)="/(assets/[^"]+)"', index)]
    first_bytes = sum(gz(DIST / f) for f in first)
    scripts = sorted((DIST / "assets").glob("*.js"))
    chunks = {p.name: gz(p) for p in scripts if f"assets/{p.name}" not in first}
    plot = sum(v for k, v in chunks.items() if k.startswith("plotly"))
    return {"first_page_files": first, "first_page_gzip": first_bytes, "lazy_chunks_gzip": chunks,
            "plot_chunk_gzip": plot}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def seed_studies(url: str, n: int) -> str:
    """``n`` finished studies (no runs: the list is what is measured) and a key to see them."""
    upgrade(url)
    doc = json.loads((FRONTEND / "tests" / "fixtures" / "bench_document.json").read_text())
    states = ["done", "stopped", "cancelled", "running"]
    with session_scope(url) as session:
        key = create_key(session, "bench", "user")
        for i in range(n):
            session.add(Study(owner="bench", name=f"bench study {i:04d}", document=doc,
                              state=states[i % 4], n_runs=17))
    return key


def page_metrics(base: str, key: str, n: int, rounds: int, speeds: list[int],
                 against: str | None = None) -> dict[str, Any]:
    """frontend/bench/page.mjs run against ``base`` (and ``against``, another build's server)."""
    chromium = shutil.which("chromium")
    if chromium is None:
        raise SystemExit("bench.frontend: chromium is needed (bash scripts/frontend.sh --dev)")
    r = subprocess.run(
        ["node", "bench/page.mjs"], cwd=FRONTEND, capture_output=True, text=True, timeout=1800,
        env={**os.environ, "BENCH_URL": base, "BENCH_KEY": key, "BENCH_STUDIES": str(n),
             "BENCH_ROUNDS": str(rounds), "BENCH_SPEEDS": ",".join(map(str, speeds)),
             "BENCH_AGAINST_URL": against or "", "BENCH_CHROMIUM": chromium},
    )
    if r.returncode != 0:
        raise SystemExit(f"bench.frontend: the page run failed:\n{r.stdout}\n{r.stderr}")
    metrics: dict[str, Any] = json.loads(r.stdout.strip().splitlines()[-1])
    return metrics


def _print(rows: list[tuple[str, ...]]) -> None:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for r in rows:
        print("  ".join(f"{c:<{w}}" for c, w in zip(r, widths, strict=True)).rstrip())


MEASURES = [  # (label, key, ratios shown)
    ("frame interval p50 (ms)", "frame_p50_ms", True),
    ("frame interval p95 (ms)", "frame_p95_ms", True),
    ("main thread CPU (ms)", "main_thread_cpu_ms_per_frame", True),
    ("  script (ms)", "script_ms_per_frame", True),
    ("  style (ms)", "style_ms_per_frame", True),
    ("  layout (ms)", "layout_ms_per_frame", True),
    ("layouts", "layouts_per_frame", False),
    ("main thread tasks, wall (ms)", "task_ms_per_frame", True),
]
COUNTS = [  # (label, key): counted over every frame of the rounds
    ("frames over 16.7 ms", "frames_over_16ms"),
    ("frames over 33.3 ms", "frames_over_33ms"),
    ("frames over 50 ms", "frames_over_50ms"),
    ("long tasks (> 50 ms)", "long_tasks"),
    ("long tasks, total ms", "long_task_ms"),
]


def _ratio(a: float, b: float) -> str:
    return f"{a / b:.2f}" if b > 0 else ""


def _speed_table(run: dict[str, Any], step: int, n: int) -> None:
    """One speed: the long list, the short one and the idle page, per frame and in all."""
    sides = [run[f"scroll_{step}"], run[f"tenth_{step}"], run["idle"]]
    tenth = min(n, 100)
    rows: list[tuple[str, ...]] = [
        (f"{step} px a frame", f"scroll {n}", f"scroll {tenth}", "idle", f"{n}/{tenth}",
         f"{n}/idle")]
    for label, key, ratios in MEASURES:
        a, b, c = (x[key] for x in sides)
        rows.append((label, *[f"{x:.2f}" for x in (a, b, c)],
                     *([_ratio(a, b), _ratio(a, c)] if ratios else ["", ""])))
    rows.append(("in all", "", "", "", "", ""))
    for label, key in COUNTS:
        total = "frames" if key.startswith("frames_") else ""
        rows.append((label, *[f"{x[key]:.0f} of {x[total]}" if total else f"{x[key]:.0f}"
                              for x in sides], "", ""))
    _print(rows)


def _against_table(page: dict[str, Any], speeds: list[int], n: int) -> None:
    """This build over the other one (``--against``), measure by measure, speed by speed."""
    other = page["against"]
    keys = [k for s in speeds for k in (f"scroll_{s}", f"tenth_{s}")] + ["idle"]
    rows: list[tuple[str, ...]] = [("this build / against", *[
        k.replace("scroll_", f"{n}, ").replace("tenth_", f"{min(n, 100)}, ") + ("" if k == "idle"
                                                                              else " px")
        for k in keys])]
    for label, key, ratios in MEASURES:
        if ratios:
            rows.append((label, *[f"{page[k][key]:.2f} / {other[k][key]:.2f} = "
                                  f"{_ratio(page[k][key], other[k][key])}" for k in keys]))
    for label, key in COUNTS[:3]:
        rows.append((label, *[f"{page[k][key]} / {other[k][key]}" for k in keys]))
    print(f"\nthis build against --against, measured in the same rounds ({other['rows_in_dom']} "
          f"rows in the DOM at the top there, {page['rows_in_dom']} here):")
    _print(rows)


def print_table(sizes: dict[str, Any], page: dict[str, Any], n: int,
                result: dict[str, Any]) -> None:
    """The bundle and paint figures, then each speed's scroll against its controls."""
    _print([
        ("first page, gzip", f"{sizes['first_page_gzip'] / 1024:.1f} KiB"),
        ("plot chunk (Plotly), gzip", f"{sizes['plot_chunk_gzip'] / 1024:.1f} KiB"),
        *[(f"lazy chunk {k}, gzip", f"{v / 1024:.1f} KiB")
          for k, v in sizes["lazy_chunks_gzip"].items() if not k.startswith("plotly")],
        ("first contentful paint (sign-in page)", f"{page['fcp_signin_ms']:.0f} ms"),
        ("first contentful paint (studies, signed in)", f"{page['fcp_studies_ms']:.0f} ms"),
        (f"{n} studies listed after", f"{page['list_ready_ms']:.0f} ms"),
        (f"table rows in the DOM (of {n}): at the top / while scrolling",
         f"{page['rows_in_dom']} / {page['rows_in_dom_scrolling_min']}-"
         f"{page['rows_in_dom_scrolling_max']}"),
        ("machine load (1 min) / CPUs", f"{result['load_average_1min']:.1f} / {result['cpus']}"),
    ])
    speeds = page["speeds_px_per_frame"]
    print(f"\n{page['rounds']} rounds of {page['frames_per_round']} frames a measure: the list of "
          f"{n} scrolled down from the top at {' and '.join(map(str, speeds))} px a frame; "
          f"controls on the same page: the list filtered to {min(n, 100)} studies, scrolled "
          f"down and up at that speed ({page['rows_in_dom_tenth_scrolling_max']} rows in the "
          f"DOM at most), and the page idle")
    for step in speeds:
        print()
        _speed_table(page, step, n)
    if page.get("against"):
        _against_table(page, speeds, n)


@contextmanager
def serving(url: str, tmp: Path, dist: Path | None = None) -> Iterator[str]:
    """``demdoe serve`` of the database at ``url`` (and the build ``dist``) on a free port."""
    env = {**os.environ, "DEMDOE_DATABASE_URL": url, "DEMDOE_REQUIRE_SOLVER": "0",
           "DEMDOE_RUNS_ROOT": str(tmp / "runs"), "PYTHONPATH": str(ROOT)}
    if dist is not None:
        env["DEMDOE_DASHBOARD_DIR"] = str(dist.resolve())
    port = _free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "api.cli", "serve", "--port", str(port), "--log-level",
         "warning"],
        env=env, cwd=ROOT, start_new_session=True,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        for _ in range(240):
            try:
                if httpx.get(f"{base}/health", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.25)
        yield base
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=30)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.frontend", description=__doc__)
    p.add_argument("--studies", type=int, default=1000)
    p.add_argument("--rounds", type=int, default=3,
                   help="rounds of every measure, alternated so load changes fall on all")
    p.add_argument("--speeds", default="300,100",
                   help="scroll speeds, px a frame, comma-separated (the first sets the frames)")
    p.add_argument("--against", type=Path, default=None,
                   help="another build (a dist directory) measured in the same rounds")
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "frontend.json")
    args = p.parse_args(argv)
    if not (DIST / "index.html").is_file():
        raise SystemExit("bench.frontend: the dashboard is not built (bash scripts/frontend.sh)")
    if args.against is not None and not (args.against / "index.html").is_file():
        raise SystemExit(f"bench.frontend: --against {args.against} holds no index.html")
    speeds = [int(x) for x in args.speeds.split(",")]
    sizes = bundle_sizes()
    with tempfile.TemporaryDirectory() as tmp:
        url = f"sqlite:///{Path(tmp) / 'bench.db'}"
        key = seed_studies(url, args.studies)
        with serving(url, Path(tmp)) as base:
            if args.against is None:
                page = page_metrics(base, key, args.studies, args.rounds, speeds)
            else:
                with serving(url, Path(tmp), args.against) as other:
                    page = page_metrics(base, key, args.studies, args.rounds, speeds, other)
    result = {"bundle": sizes, "page": page, "studies": args.studies,
              "against": str(args.against) if args.against else None,
              "load_average_1min": os.getloadavg()[0], "cpus": os.cpu_count()}
    print_table(sizes, page, args.studies, result)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
