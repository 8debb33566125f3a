"""Where a run's files live: ``<runs_root>/study-<id>/run-<no>/attempt-<k>``.

Each claim of a run (``runs.tries``, counted for good) works in a directory of its own, so
a retried attempt never sees, nor overwrites, the files of an earlier one that was killed
or superseded while writing. The run's files are those of its latest attempt
(:func:`files_dir`); the earlier attempts stay beside it for a post-mortem. Runs stored
before attempt directories existed have their files in ``run-<no>`` itself, which
:func:`files_dir` still finds.

Names are built from integers only, so no user text ever becomes a path.
"""

from __future__ import annotations

import io
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from solver.backends.base import ATTEMPT_PREFIX, run_name  # the backends read the layout too

REPORT_FILE = "report.html"  # the study's HTML report, in the study directory


def run_dir(root: Path, study_id: int, run_no: int) -> Path:
    """The run's directory: its attempts' directories (or, stored before them, its files)."""
    return Path(root) / f"study-{int(study_id):06d}" / run_name(run_no)


def attempt_dir(root: Path, study_id: int, run_no: int, attempt: int) -> Path:
    """Where the run's ``attempt``-th claim works (``attempt`` counts from 1)."""
    return run_dir(root, study_id, run_no) / f"{ATTEMPT_PREFIX}{int(attempt)}"


def attempt_of(root: Path, path: Path) -> tuple[int, int, int] | None:
    """``(study_id, run_no, attempt)`` of an attempt directory under ``root`` (the inverse
    of :func:`attempt_dir`), or None for any other path."""
    try:
        parts = Path(path).resolve().relative_to(Path(root).resolve()).parts
    except ValueError:
        return None
    if len(parts) != 3:
        return None
    numbers = [_number(part, prefix)
               for part, prefix in zip(parts, ("study-", "run-", ATTEMPT_PREFIX), strict=True)]
    if None in numbers:
        return None
    study, run, attempt = (int(n) for n in numbers if n is not None)
    return study, run, attempt


def _number(name: str, prefix: str) -> str | None:
    """The digits after ``prefix`` in a directory name, or None when it is not that."""
    digits = name[len(prefix):] if name.startswith(prefix) else ""
    return digits if digits.isdigit() else None


def attempts_on_disk(directory: Path) -> list[tuple[int, Path]]:
    """The attempt directories in a run directory, by attempt number."""
    found: list[tuple[int, Path]] = []
    if not directory.is_dir():
        return found
    for path in directory.iterdir():
        k = _number(path.name, ATTEMPT_PREFIX)
        if k is not None and path.is_dir() and not path.is_symlink():
            found.append((int(k), path))
    return sorted(found)


def files_dir(root: Path, study_id: int, run_no: int) -> Path | None:
    """The directory holding the run's files: its latest attempt's (the one that won, as a
    completed run is never claimed again), or the run directory itself for a run stored
    before attempt directories; ``None`` when no attempt has started."""
    directory = run_dir(root, study_id, run_no)
    attempts = attempts_on_disk(directory)
    if attempts:
        return attempts[-1][1]
    return directory if directory.is_dir() else None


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
