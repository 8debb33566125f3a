"""`demdoe analyze` starts without scipy.stats, pydoe or pymoo (issue 25: most of a
command's wall time was imports, ~3 s of scipy.stats pulled in by pydoe).

Timing is measured in bench.stats; this test checks what makes it fast, in a fresh
interpreter: the analysis path must not import those modules, so a new module-level import
of them anywhere on the path (as a merge once brought back through the design package)
fails here.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("scipy.stats", "pydoe", "pymoo", "sklearn", "matplotlib")

PROBE = """
import io, json, sys, contextlib
from solver.cli.main import main
out = io.StringIO()
with contextlib.redirect_stdout(out):
    try:
        main(["analyze", "examples/reference_study.yaml",
              "--results", "examples/reference_bbd_results.csv", "--json"])
    except SystemExit as e:
        assert not e.code, e.code
doc = json.loads(out.getvalue())
print(json.dumps({"loaded": sorted(m for m in sys.modules if m.split('.')[0] in
                  ("scipy", "pydoe", "pymoo", "sklearn", "matplotlib")),
                  "responses": sorted(doc["responses"])}))
"""


def test_analyze_imports_no_heavy_module() -> None:
    res = subprocess.run([sys.executable, "-c", PROBE], cwd=ROOT, capture_output=True,
                         text=True, timeout=120, env={"PYTHONPATH": str(ROOT),
                                                      "PATH": "/usr/bin:/bin"})
    assert res.returncode == 0, res.stderr[-2000:]
    found = json.loads(res.stdout.strip().splitlines()[-1])
    assert found["responses"], "the analysis produced no responses"
    heavy = [m for m in found["loaded"] if m == "pydoe" or m.startswith(HEAVY)]
    assert heavy == [], f"imported on the analysis path: {heavy[:10]}"
