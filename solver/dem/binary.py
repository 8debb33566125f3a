"""Where our LIGGGHTS binary is.

The binary is built by ``scripts/build_liggghts.sh`` into a cache outside the work tree, in a
directory named by a key over everything that determines it (the upstream source's SHA-256,
our patches and C++ styles, the build flavour). A change to any of our C++ files therefore
points here at a binary that does not exist yet, instead of silently running a stale one.
The key is computed the same way as the script does; a test holds the two together.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from solver.errors import SimulationError

#: Must equal RECIPE in scripts/build_liggghts.sh (bumped when build steps or flags change).
RECIPE = 3
#: SHA-256 of Debian's liggghts_3.8.0+repack1.orig.tar.xz, the only upstream input.
SOURCE_SHA256 = "c18721d9a870c5170f03b91e4f1ffe13335c66ed1f0ff2c64ebd3be91c37867a"
FLAVOURS = ("serial", "mpi")
BINARY_NAME = "lmp_demdoe"
_KEYED_SUFFIXES = (".cpp", ".h", ".patch")
_SETUP_HINT = "run bash scripts/setup.sh (it builds LIGGGHTS), or set DEMDOE_LIGGGHTS"


def native_dir() -> Path:
    """Our C++ sources and patches, shipped inside the package."""
    return Path(__file__).resolve().parent / "native"


def default_flavour() -> str:
    """The flavour the install builds: MPI only when asked for, as the script does."""
    return "mpi" if os.environ.get("DEMDOE_LIGGGHTS_MPI", "0") == "1" else "serial"


def cache_root() -> Path:
    """``$DEMDOE_CACHE`` or ``$XDG_CACHE_HOME/demdoe`` or ``~/.cache/demdoe``, then liggghts/."""
    root = os.environ.get("DEMDOE_CACHE")
    if not root:
        xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        root = str(Path(xdg) / "demdoe")
    return Path(root) / "liggghts"


def key_material(flavour: str | None = None, native: Path | None = None) -> str:
    """The text whose hash is the cache key, line for line as the build script prints it."""
    flavour = flavour or default_flavour()
    if flavour not in FLAVOURS:
        raise SimulationError(
            f"unknown LIGGGHTS build flavour {flavour!r}",
            field="flavour",
            hint=f"one of {', '.join(FLAVOURS)}",
            retryable=False,
        )
    native = native or native_dir()
    files = sorted(
        p.relative_to(native).as_posix()
        for p in native.rglob("*")
        if p.is_file() and p.name.endswith(_KEYED_SUFFIXES)
    )
    lines = [f"recipe {RECIPE}", f"source {SOURCE_SHA256}", f"flavour {flavour}"]
    for rel in files:
        digest = hashlib.sha256((native / rel).read_bytes()).hexdigest()
        lines.append(f"file {rel} {digest}")
    return "".join(line + "\n" for line in lines)


def build_key(flavour: str | None = None, native: Path | None = None) -> str:
    """First 16 hex digits of the SHA-256 of :func:`key_material`."""
    return hashlib.sha256(key_material(flavour, native).encode()).hexdigest()[:16]


def cached_binary(flavour: str | None = None) -> Path:
    """Where the build script puts the binary for the current sources (it may not exist)."""
    return cache_root() / build_key(flavour) / BINARY_NAME


def liggghts_binary(flavour: str | None = None) -> Path:
    """The LIGGGHTS binary to run: ``$DEMDOE_LIGGGHTS`` if set, else the cached build.

    Raises SimulationError (not retryable: retrying cannot build it) when it is absent.
    """
    override = os.environ.get("DEMDOE_LIGGGHTS")
    if override:
        path = Path(override).expanduser()
        if not (path.is_file() and os.access(path, os.X_OK)):
            raise SimulationError(
                f"DEMDOE_LIGGGHTS={override} is not an executable file",
                field="DEMDOE_LIGGGHTS",
                hint=_SETUP_HINT,
                retryable=False,
            )
        return path
    path = cached_binary(flavour)
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise SimulationError(
            f"no LIGGGHTS build for the current sources at {path}",
            field="liggghts.binary",
            hint=_SETUP_HINT,
            retryable=False,
        )
    return path
