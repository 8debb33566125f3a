"""The whole study document's JSON schema, with the simulation block of every backend.

``Study.simulation`` is a free mapping in the study schema (the core's study model does not
know the backends); each backend validates it with its own model. This schema puts those
models in place, so a walk over a document (:func:`solver.study.paths.path_fields`) sees
every field a backend will read, and the API can publish what a document may hold.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

from solver.backends.surrogate import SurrogateSpec
from solver.study.schema import Study


def _run_overrides() -> dict[str, Any]:
    """The LIGGGHTS block's ``run``: any run-specification field (the factors come from the
    design, so none is required here)."""
    from solver.dem.model.spec import RunSpec

    schema = RunSpec.model_json_schema(ref_template="#/$defs/{model}")
    schema.pop("required", None)
    schema["title"] = "RunOverrides"
    return schema


def _liggghts_block() -> dict[str, Any]:
    from solver.dem.model.study_block import SimulationBlock

    schema = SimulationBlock.model_json_schema(ref_template="#/$defs/{model}")
    run = _run_overrides()
    defs = {**schema.pop("$defs", {}), **run.pop("$defs", {})}
    schema["properties"]["run"] = run
    schema["$defs"] = defs
    return schema


@lru_cache(maxsize=1)
def _schema() -> dict[str, Any]:
    study = Study.model_json_schema(ref_template="#/$defs/{model}")
    defs: dict[str, Any] = study.setdefault("$defs", {})
    blocks = []
    for block in (
        SurrogateSpec.model_json_schema(ref_template="#/$defs/{model}"),
        _liggghts_block(),
    ):
        defs.update(block.pop("$defs", {}))
        name = str(block.get("title", "Block"))
        defs[name] = block
        blocks.append({"$ref": f"#/$defs/{name}"})
    sim = study["properties"]["simulation"]
    study["properties"]["simulation"] = {
        "anyOf": [*blocks, {"type": "null"}],
        "default": None,
        "description": sim.get("description", ""),
        "title": sim.get("title", "Simulation"),
    }
    return study


def document_schema() -> dict[str, Any]:
    """The study document's JSON schema (``$defs`` inside), built once: read it, never change
    it (copy it first)."""
    return _schema()
