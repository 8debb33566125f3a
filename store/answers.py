"""A stored document as the API answers it: pydantic's JSON of it, kept beside it.

The hot GETs (a study, a page of studies) answer each study's document as it is stored.
Decoding the stored JSON and having pydantic encode it again cost some 230 us per 2 kB
document, about two thirds of a page of 20 studies' API CPU (docs/service.md, Load). The
stored ``document`` column cannot be copied into the answer instead: it holds
``json.dumps`` text (``", "`` separators, non-ASCII escaped, ``1e-05``) where the answer has
pydantic's (compact, UTF-8, ``0.00001``, non-finite floats as ``null``). So each writer of
a document also stores this serialisation of it (``studies.document_json``, migration
0011), and the hot GETs splice it into their answers (``api/schemas.py``).

This is the one definition of those bytes: the table's ``document`` setter calls it on
every write (``store/tables.py``), and migration 0011 calls it for the rows stored before.
If the answer's type for a document changed, this would have to change with it, and a
migration would have to write the column again (the byte-for-byte tests in
``tests/service/test_answer_json.py`` compare the answers with pydantic's).
"""

from __future__ import annotations

from typing import Any

from pydantic import TypeAdapter
from pydantic_core import PydanticSerializationError

_DOCUMENT: TypeAdapter[dict[str, Any]] = TypeAdapter(dict[str, Any])
"""``StudyOut.document``'s type with pydantic's default configuration, as the model's."""


def document_json(document: dict[str, Any] | None) -> str | None:
    """The bytes (as text) pydantic writes for ``document`` in an answer, or None when it
    cannot write them (e.g. a lone surrogate in a string): that row's GETs then take the
    old path and answer what they always did."""
    if document is None:
        return None
    try:
        return _DOCUMENT.dump_json(document).decode()
    except PydanticSerializationError:
        return None
