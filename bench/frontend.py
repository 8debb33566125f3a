"""Dashboard benchmark: bundle sizes, first paint on localhost, a list of 1,000 studies.

1. gzip size of what the first page loads (index.html, the entry script and its CSS, the
   modules it preloads) and of the lazy chunks (the study pages; Plotly's);
2. ``demdoe serve`` on a throwaway SQLite database holding ``--studies`` studies, opened in
   Debian's chromium by frontend/bench/page.mjs: first contentful paint, time until the
   whole list is listed, rows in the DOM at every step of a scroll (virtualised: bounded
   whatever the number of studies), and what scrolling the list from top to bottom costs
   per frame against two controls in the same run, as many frames each on the same page:
   the list filtered to 100 studies scrolled at the same speed (the cost of a frame should
   not grow with the list), and the page idle (what the machine's load alone does to a
   frame). Each is measured as frame intervals, long tasks, and the renderer main thread's
   CPU, script, style and layout time and layout count (Chromium's counters; CPU time is
   what a loaded machine's wait for a core does not inflate, so it says whether the list
   itself is heavy against the 16.7 ms a frame has at 60 Hz).
Prints a table and writes JSON (``--out``). Usage: python -m bench.frontend [--rounds 3]
Needs the build and the npm packages (bash scripts/frontend.sh --dev).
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


def page_metrics(base: str, key: str, n: int, rounds: int) -> dict[str, Any]:
    chromium = shutil.which("chromium")
    if chromium is None:
        raise SystemExit("bench.frontend: chromium is needed (bash scripts/frontend.sh --dev)")
    r = subprocess.run(
        ["node", "bench/page.mjs"], cwd=FRONTEND, capture_output=True, text=True, timeout=900,
        env={**os.environ, "BENCH_URL": base, "BENCH_KEY": key, "BENCH_STUDIES": str(n),
             "BENCH_ROUNDS": str(rounds),
             "BENCH_CHROMIUM": chromium},
    )
    if r.returncode != 0:
        raise SystemExit(f"bench.frontend: the page run failed:\n{r.stdout}\n{r.stderr}")
    metrics: dict[str, Any] = json.loads(r.stdout.strip().splitlines()[-1])
    return metrics


def _print(rows: list[tuple[str, ...]]) -> None:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for r in rows:
        print("  ".join(f"{c:<{w}}" for c, w in zip(r, widths, strict=True)).rstrip())


def print_table(sizes: dict[str, Any], page: dict[str, Any], n: int,
                result: dict[str, Any]) -> None:
    """The bundle and paint figures, then the scroll against its control, side by side."""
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
    sides = [page["scroll"], page["tenth"], page["idle"]]
    tenth = min(n, 100)
    print(f"\n{page['rounds']} rounds of {page['frames_per_round']} frames each: the list of {n} "
          f"scrolled top to bottom, {page['scroll_px_per_frame']} px a frame; controls on the same "
          f"page: the list filtered to {tenth} studies, scrolled down and up at that speed "
          f"({page['rows_in_dom_tenth_scrolling_max']} rows in the DOM at most), and the page idle")

    def row(label: str, key: str, ratios: bool = True) -> tuple[str, ...]:
        cells = [f"{x[key]:.2f}" for x in sides]
        a, b, c = (x[key] for x in sides)
        rs = [f"{a / d:.2f}" if ratios and d > 0 else "" for d in (b, c)]
        return (label, *cells, *rs)

    def count(label: str, key: str, total: str) -> tuple[str, ...]:
        return (label, *[f"{x[key]:.0f} of {x[total]}" if total else f"{x[key]:.0f}"
                         for x in sides], "", "")

    _print([
        ("per frame", f"scroll {n}", f"scroll {tenth}", "idle", f"{n}/{tenth}", f"{n}/idle"),
        row("frame interval p50 (ms)", "frame_p50_ms"),
        row("frame interval p95 (ms)", "frame_p95_ms"),
        row("main thread CPU (ms)", "main_thread_cpu_ms_per_frame"),
        row("  script (ms)", "script_ms_per_frame"),
        row("  style (ms)", "style_ms_per_frame"),
        row("  layout (ms)", "layout_ms_per_frame"),
        row("layouts", "layouts_per_frame", ratios=False),
        row("main thread tasks, wall (ms)", "task_ms_per_frame"),
        ("in all", "", "", "", "", ""),
        count("frames over 50 ms", "frames_over_50ms", "frames"),
        count("long tasks (> 50 ms)", "long_tasks", ""),
        count("long tasks, total ms", "long_task_ms", ""),
    ])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.frontend", description=__doc__)
    p.add_argument("--studies", type=int, default=1000)
    p.add_argument("--rounds", type=int, default=3,
                   help="scroll-then-idle rounds, alternated so load changes fall on both")
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "frontend.json")
    args = p.parse_args(argv)
    if not (DIST / "index.html").is_file():
        raise SystemExit("bench.frontend: the dashboard is not built (bash scripts/frontend.sh)")
    sizes = bundle_sizes()
    with tempfile.TemporaryDirectory() as tmp:
        url = f"sqlite:///{Path(tmp) / 'bench.db'}"
        key = seed_studies(url, args.studies)
        env = {**os.environ, "DEMDOE_DATABASE_URL": url, "DEMDOE_REQUIRE_SOLVER": "0",
               "DEMDOE_RUNS_ROOT": str(Path(tmp) / "runs"), "PYTHONPATH": str(ROOT)}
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
            page = page_metrics(base, key, args.studies, args.rounds)
        finally:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=30)
    result = {"bundle": sizes, "page": page, "studies": args.studies,
              "load_average_1min": os.getloadavg()[0], "cpus": os.cpu_count()}
    print_table(sizes, page, args.studies, result)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
