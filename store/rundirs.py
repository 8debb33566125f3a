"""Where a run's files live: ``<runs_root>/study-<id>/run-<no>``, one directory per run.

The name is built from integers only, so no user text ever becomes a path.
"""

from __future__ import annotations

import io
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

REPORT_FILE = "report.html"  # the study's HTML report, in the study directory


def run_dir(root: Path, study_id: int, run_no: int) -> Path:
    return Path(root) / f"study-{int(study_id):06d}" / f"run-{int(run_no):04d}"


def study_dir(root: Path, study_id: int) -> Path:
    return Path(root) / f"study-{int(study_id):06d}"


def zip_members(directory: Path) -> list[Path]:
    """The files a zip of ``directory`` holds (symlinks and anything outside it left out)."""
    base = directory.resolve()
    return [
        path
        for path in sorted(directory.rglob("*"))
        if not path.is_symlink() and path.is_file() and path.resolve().is_relative_to(base)
    ]


class _Pipe(io.RawIOBase):
    """A write-only stream whose bytes are taken out as they come (zipfile writes to it)."""

    def __init__(self) -> None:
        self._chunks: list[bytes] = []

    def writable(self) -> bool:
        return True

    def write(self, data: Any) -> int:
        self._chunks.append(bytes(data))
        return len(data)

    def take(self) -> bytes:
        out = b"".join(self._chunks)
        self._chunks.clear()
        return out


def zip_stream(directory: Path, arc_root: str, chunk: int = 1 << 20) -> Iterator[bytes]:
    """The directory as a zip, produced piece by piece: a run directory of gigabytes is never
    held in memory (the zip is written with data descriptors, as to a pipe)."""
    pipe = _Pipe()
    with zipfile.ZipFile(pipe, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for path in zip_members(directory):
            name = f"{arc_root}/{path.relative_to(directory)}"
            with path.open("rb") as src, zf.open(name, "w", force_zip64=True) as dst:
                while block := src.read(chunk):
                    dst.write(block)
                    if data := pipe.take():
                        yield data
            if data := pipe.take():
                yield data
    yield pipe.take()
