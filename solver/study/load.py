"""Reading a study document from YAML or JSON into a validated :class:`Study`.

Pydantic's errors are turned into :class:`InputError` whose ``field`` is the dotted path
(``factors.0.high``), because that is what a user can find in their file.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from solver.errors import InputError
from solver.study.schema import Study
from solver.textfiles import read_text


def _field_path(loc: tuple[int | str, ...]) -> str:
    return ".".join(str(p) for p in loc) or "study"


# a whole-document check names the field it is about first: "design.budget: 5 is ..."
_NAMED = re.compile(r"^([A-Za-z_]\w*(?:\.\w+)*): (.+)$", re.DOTALL)


def validation_error_to_input_error(err: ValidationError) -> InputError:
    """The first problem pydantic found, as one named field and reason."""
    first = err.errors()[0]
    reason = str(first["msg"]).removeprefix("Value error, ")
    extra = len(err.errors()) - 1
    hint = f"{extra} more problem(s) in the document" if extra else None
    field = _field_path(tuple(first["loc"]))
    named = _NAMED.match(reason) if not first["loc"] else None
    if named:  # the study-level validators (check_adaptive) say which field they refuse
        field, reason = named.group(1), named.group(2)
    return InputError(reason, field=field, hint=hint)


def study_from_mapping(data: Mapping[str, Any]) -> Study:
    """Validate an already parsed document (the API body or a parsed file)."""
    if not isinstance(data, Mapping):
        raise InputError("the study document must be a mapping of keys to values", field="study")
    try:
        return Study.model_validate(dict(data))
    except ValidationError as err:
        raise validation_error_to_input_error(err) from None


def load_study(path: str | Path) -> Study:
    """Read and validate a study file (``.yaml``, ``.yml`` or ``.json``)."""
    p = Path(path)
    text = read_text(p, "study")
    try:
        data = json.loads(text) if p.suffix.lower() == ".json" else yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as err:
        raise InputError(
            f"cannot parse {p.name}: {str(err).splitlines()[0]}", field="study"
        ) from None
    return study_from_mapping(data)
