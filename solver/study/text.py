"""Bounded, storable text: what a study document's strings may hold.

Every string that arrives in a document is stored (SQLite, PostgreSQL), rendered (reports,
the dashboard) and sometimes analysed, so it is bounded: a name or unit of half a megabyte
once held the analysis queue for minutes. NUL and lone surrogates (JSON allows ``\\u0000``
and ``\\ud800``; PostgreSQL and UTF-8 encoders do not) are refused with the field named.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any

from pydantic import AfterValidator, StringConstraints

from solver.errors import InputError

NAME_MAX = 200
"""Study and schedule names (the database column)."""
LABEL_MAX = 64
"""Units, symbols, column names."""
DESCRIPTION_MAX = 10_000
TEXT_MAX = 10_000
"""Any other string in a document, key or value."""


def text_problem(value: str) -> str | None:
    """Why ``value`` cannot be stored as text, or ``None``."""
    if "\x00" in value:
        return "must not contain NUL characters"
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        return "must be valid Unicode (it holds a lone surrogate)"
    return None


def _storable(value: str) -> str:
    problem = text_problem(value)
    if problem:
        raise ValueError(problem)
    return value


Name = Annotated[str, StringConstraints(max_length=NAME_MAX), AfterValidator(_storable)]
Storable = Annotated[str, AfterValidator(_storable)]
"""Text of any length (the request's size limit bounds it) that the database can store."""
Label = Annotated[str, StringConstraints(max_length=LABEL_MAX), AfterValidator(_storable)]
Description = Annotated[
    str, StringConstraints(max_length=DESCRIPTION_MAX), AfterValidator(_storable)
]
Cron = Annotated[str, StringConstraints(max_length=120), AfterValidator(_storable)]
"""A cron expression: five fields, the database column's length at most."""


def check_document_text(document: Any, limit: int = TEXT_MAX, at: str = "") -> None:
    """Refuse any key or string value of ``document`` that is too long or not storable,
    naming its dotted field; the schema's tighter bounds apply afterwards."""
    if isinstance(document, str):
        problem = text_problem(document)
        if problem is None and len(document) > limit:
            problem = f"is {len(document)} characters long, at most {limit} are accepted"
        if problem:
            raise InputError(problem, field=at or "document")
    elif isinstance(document, Mapping):
        for key, value in document.items():
            name = str(key)
            where = f"{at}.{name}" if at else name
            if isinstance(key, str):
                problem = text_problem(key)
                if problem is None and len(key) > LABEL_MAX * 4:
                    problem = f"a key of {len(key)} characters; at most {LABEL_MAX * 4}"
                if problem:
                    safe = name.encode("utf-8", "replace").decode("utf-8")[:40]
                    raise InputError(problem, field=f"{at}.{safe}" if at else safe)
            check_document_text(value, limit, where)
    elif isinstance(document, list | tuple):
        for i, value in enumerate(document):
            check_document_text(value, limit, f"{at}.{i}" if at else str(i))
