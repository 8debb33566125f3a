"""The worker image finds its own LIGGGHTS: build (as root) and runs (as another user) resolve
the binary through one setting, DEMDOE_CACHE, not through whoever's home directory.

No Docker engine runs here, so the image's two sides are reproduced on this machine: the
build script with root's HOME, the runner's resolver (solver/dem/binary.py) with the HOME of
another user that has none (what differed between the image's build and its runs: the
image's Python is readable by every user, this machine's is not, so the HOME stands in).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.service.helpers import ROOT

DOCKERFILE = ROOT / "deploy" / "Dockerfile.worker"


def _env_value(name: str) -> str:
    match = re.search(rf"\b{name}=(\S+)", DOCKERFILE.read_text())
    assert match, f"{DOCKERFILE.name} sets no {name}"
    return match.group(1)


def test_the_image_sets_the_cache_before_it_builds_and_runs_as_a_user() -> None:
    text = DOCKERFILE.read_text()
    cache = _env_value("DEMDOE_CACHE")
    assert cache.startswith("/") and not cache.startswith(("/root", "/home"))
    env_at = text.index("DEMDOE_CACHE=")
    builds = [m.start() for m in re.finditer(r"build_liggghts\.sh", text)]
    assert builds and all(b > env_at for b in builds)
    assert "DEMDOE_LIGGGHTS_MPI=1 bash scripts/build_liggghts.sh" in text  # ranks need it
    user_at = text.rindex("\nUSER ")
    assert user_at > max(builds) and text[user_at:].split()[1] != "root"


@pytest.mark.parametrize("flavour", ["serial", "mpi"])
def test_build_and_runner_resolve_the_same_binary_for_any_user(
    tmp_path: Path, flavour: str
) -> None:
    cache = str(tmp_path / "cache")
    build_env = {**os.environ, "HOME": "/root", "DEMDOE_CACHE": cache,
                 "DEMDOE_LIGGGHTS_MPI": "1" if flavour == "mpi" else "0"}
    built = subprocess.run(["bash", str(ROOT / "scripts" / "build_liggghts.sh"),
                            "--print-binary"], env=build_env, capture_output=True,
                           text=True, check=True).stdout.strip()
    probe = ("import sys; from solver.dem.binary import cached_binary; "
             f"print(cached_binary({flavour!r}))")
    run_env = {"PATH": os.environ["PATH"], "HOME": "/nonexistent", "DEMDOE_CACHE": cache,
               "PYTHONPATH": str(ROOT)}
    resolved = subprocess.run([sys.executable, "-c", probe],
                              env=run_env, capture_output=True, text=True, cwd="/",
                              check=True).stdout.strip()
    assert resolved == built
    assert resolved.startswith(cache + "/liggghts/") and resolved.endswith("/lmp_demdoe")
