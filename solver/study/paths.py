"""Fields that name a file on the machine that reads the document, found by one rule.

A study document read by the CLI may name files beside it (a parameter table, a results CSV
to fit a surrogate to). The same document arriving over the network must not make a server
open its files, so every such field is typed :data:`ServerPath`, which marks it in the JSON
schema (``x-demdoe-path``). :func:`path_fields` walks a document against a schema and
returns every marked value it holds, wherever it sits, so the API refuses or confines them
all with one rule and a new path field is covered by being typed, never by being listed.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Annotated, Any

from pydantic import Field

PATH_MARK = "x-demdoe-path"
"""The JSON-schema keyword that marks a field naming a file of the reading machine."""

ServerPath = Annotated[
    Path,
    Field(json_schema_extra={PATH_MARK: True}),
]
"""A file path read by the process that loads the document (CLI: the user's own files)."""


def path_fields(schema: Mapping[str, Any], document: Any) -> list[tuple[str, Any]]:
    """Every ``(dotted field, value)`` of ``document`` at a marked place of ``schema``.

    The walk follows ``$ref`` (into ``$defs`` or ``components/schemas``), properties,
    additional properties (every key of a free mapping), items and every alternative of
    ``anyOf``/``oneOf``/``allOf``, so a value is found whichever alternative it was meant
    for. ``null`` values are skipped (an unset optional path names no file).
    """
    found: dict[str, Any] = {}
    for field, value in _walk(schema, schema, document, (), frozenset()):
        if value is not None:
            found.setdefault(field, value)
    return list(found.items())


def marked_places(schema: Mapping[str, Any]) -> list[str]:
    """The dotted places of ``schema`` that are marked; ``*`` stands for any key or index."""
    places: list[str] = []
    _places(schema, schema, (), frozenset(), places)
    return sorted(set(places))


def _resolve(root: Mapping[str, Any], node: Mapping[str, Any]) -> tuple[Mapping[str, Any], str]:
    ref = node.get("$ref")
    if not isinstance(ref, str) or not ref.startswith("#/"):
        return node, ""
    target: Any = root
    for part in ref[2:].split("/"):
        target = target.get(part, {}) if isinstance(target, Mapping) else {}
    return (target if isinstance(target, Mapping) else {}), ref


def _alternatives(node: Mapping[str, Any]) -> list[Mapping[str, Any]]:
    out: list[Mapping[str, Any]] = []
    for key in ("anyOf", "oneOf", "allOf"):
        for alt in node.get(key, ()) or ():
            if isinstance(alt, Mapping):
                out.append(alt)
    return out


def _walk(
    root: Mapping[str, Any],
    node: Mapping[str, Any],
    value: Any,
    at: tuple[str, ...],
    seen: frozenset[tuple[str, tuple[str, ...]]],
) -> Iterator[tuple[str, Any]]:
    node, ref = _resolve(root, node)
    if ref:
        if (ref, at) in seen:
            return
        seen = seen | {(ref, at)}
    if node.get(PATH_MARK):
        yield ".".join(at), value
    for alt in _alternatives(node):
        yield from _walk(root, alt, value, at, seen)
    if isinstance(value, Mapping):
        props = node.get("properties") or {}
        extra = node.get("additionalProperties")
        for key, item in value.items():
            sub = props.get(key)
            if sub is None and isinstance(extra, Mapping):
                sub = extra
            if isinstance(sub, Mapping):
                yield from _walk(root, sub, item, (*at, str(key)), seen)
    elif isinstance(value, list | tuple):
        items = node.get("items")
        prefix = node.get("prefixItems") or []
        for i, item in enumerate(value):
            sub = prefix[i] if i < len(prefix) else items
            if isinstance(sub, Mapping):
                yield from _walk(root, sub, item, (*at, str(i)), seen)


def _places(
    root: Mapping[str, Any],
    node: Mapping[str, Any],
    at: tuple[str, ...],
    seen: frozenset[str],
    out: list[str],
) -> None:
    node, ref = _resolve(root, node)
    if ref:
        if ref in seen:
            return
        seen = seen | {ref}
    if node.get(PATH_MARK):
        out.append(".".join(at))
    for alt in _alternatives(node):
        _places(root, alt, at, seen, out)
    for key, sub in (node.get("properties") or {}).items():
        if isinstance(sub, Mapping):
            _places(root, sub, (*at, key), seen, out)
    extra = node.get("additionalProperties")
    if isinstance(extra, Mapping):
        _places(root, extra, (*at, "*"), seen, out)
    items = node.get("items")
    if isinstance(items, Mapping):
        _places(root, items, (*at, "*"), seen, out)
    for sub in node.get("prefixItems") or []:
        if isinstance(sub, Mapping):
            _places(root, sub, (*at, "*"), seen, out)
