"""Reading the user's text files: UTF-8 or a named error, CSV or a named error.

A study, parameter or results file that is not UTF-8 (a spreadsheet's Latin-1 export), or
a CSV whose field passes the csv module's limit, ends in one line naming the file's field
(CLI exit 2, API 422) instead of a traceback. The API's uploads parse CSV text here too.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

from solver.errors import InputError


def read_text(path: str | Path, field: str) -> str:
    """The file's text (a UTF-8 byte-order mark dropped); missing or not UTF-8 is an error."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"no such file: {p}", field=field)
    return decode_text(p.read_bytes(), field, name=p.name)


def decode_text(data: bytes, field: str, *, name: str = "the file") -> str:
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise InputError(
            f"{name} is not UTF-8 text (byte {err.start})",
            field=field,
            hint="save it as UTF-8",
        ) from None


def csv_table(text: str, field: str) -> tuple[list[str], list[dict[str, str]]]:
    """The header and rows of CSV text; a malformed table (e.g. a field longer than the
    csv module's limit of 131,072 characters) is an error naming ``field``."""
    reader = csv.DictReader(io.StringIO(text, newline=""))
    try:
        header = list(reader.fieldnames or [])
        rows = list(reader)
    except csv.Error as err:
        raise InputError(
            f"not a readable CSV table (line {reader.line_num}): {err}", field=field
        ) from None
    return header, rows


def log_tail(path: str | Path, lines: int = 50, max_chars: int = 8000) -> str:
    """The last ``lines`` lines of a log (at most ``max_chars`` characters), read from its
    end, so a solver log of gigabytes costs one seek; a missing file is ``""``.

    The one tail of a log for every error that carries one (LIGGGHTS, the run's process,
    the worker's process group).
    """
    try:
        with Path(path).open("rb") as fh:
            fh.seek(0, 2)
            size = fh.tell()
            fh.seek(max(0, size - 4 * max_chars))
            data = fh.read()
    except OSError:
        return ""
    text = data.decode("utf-8", errors="replace")
    return "\n".join(text.splitlines()[-lines:])[-max_chars:]
