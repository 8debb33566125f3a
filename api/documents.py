"""Study documents arriving over REST: the CLI's validation, plus what a server must refuse.

The document is validated exactly as the CLI validates a file. On top, a document from the
network may not make the server read its files. One rule covers every field typed as a path
(:data:`solver.study.paths.ServerPath`, found by walking the document against the whole
document schema): without ``DEMDOE_DATA_ROOT`` every path is refused before anything is
read, with the same answer whether the file exists or not; with it, a path must lie inside
that directory and is made absolute there.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any, NamedTuple

from solver.backends import get_backend
from solver.backends.document import document_schema
from solver.design import DesignMatrix, build_design
from solver.design.capacity import check_runs_cover_model
from solver.errors import InputError
from solver.study import Study, study_from_mapping
from solver.study.paths import path_fields
from solver.study.text import check_document_text
from store.settings import Settings


class Designed(NamedTuple):
    """A parsed study with the design :func:`parse` built to check it."""

    study: Study
    design: DesignMatrix


def parse(document: Any, settings: Settings) -> Study:
    """The validated study; every path in it confined to the data root and made absolute.

    Text is checked first (NUL, lone surrogates, lengths), so no later error echoes it; a
    model order the design cannot fit is refused here, before anything is stored.
    """
    return parse_designed(document, settings).study


def parse_designed(document: Any, settings: Settings) -> Designed:
    """:func:`parse`, with the study's design (:func:`build_design`): a preview and a
    creation use that one instead of building it again (a design is deterministic, its
    run order seeded, and its arrays read-only, so one serves every consumer)."""
    check_document_text(document)
    if isinstance(document, dict):
        document = confine_paths(document, settings)
    study = study_from_mapping(document)
    get_backend(study)
    design = build_design(study)
    check_runs_cover_model(study, design)
    return Designed(study, design)


def confine_paths(document: dict[str, Any], settings: Settings) -> dict[str, Any]:
    """``document`` with each path-typed value checked (and made absolute) under the root."""
    found = path_fields(document_schema(), document)
    if not found:
        return document
    out = copy.deepcopy(document)
    for field, raw in found:
        _set(out, field, str(_check_data_path(raw, field, settings)))
    return out


def _set(doc: dict[str, Any], field: str, value: str) -> None:
    parts = field.split(".")
    node: Any = doc
    for part in parts[:-1]:
        node = node[int(part)] if isinstance(node, list) else node[part]
    if isinstance(node, list):
        node[int(parts[-1])] = value
    else:
        node[parts[-1]] = value


def _check_data_path(raw: Any, field: str, settings: Settings) -> Path:
    if settings.data_root is None:
        raise InputError(
            "file paths are not accepted over REST",
            field=field,
            hint="give the data in the document itself (e.g. a surrogate's models:), or ask "
            "the operator to set DEMDOE_DATA_ROOT",
        )
    root = settings.data_root.resolve()
    if not isinstance(raw, str) or not raw or "\x00" in raw:
        raise InputError("a path must be a non-empty string", field=field)
    path = (root / raw).resolve()
    if not path.is_relative_to(root):
        raise InputError(
            "the path leaves the service's data directory",
            field=field,
            hint="a path relative to DEMDOE_DATA_ROOT",
        )
    if not path.is_file():
        raise InputError(
            "no such file in the service's data directory",
            field=field,
            hint="a path relative to DEMDOE_DATA_ROOT",
        )
    return path


def merge(base: dict[str, Any], changes: dict[str, Any]) -> dict[str, Any]:
    """``changes`` over ``base``: mappings merge key by key; lists and values replace."""
    out = copy.deepcopy(base)
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out
