"""The run specification: everything one simulation of the chopper depends on.

The three study factors (rotor speed, forward speed, clearance) sit next to every other
exposed parameter, so two runs with equal specifications are the same simulation and a
run directory can be keyed by the specification's hash. Validation is strict and happens
here, before any file is written or LIGGGHTS starts: errors are InputError naming the
field (``clearance_cm``, ``physics.air_drag.drag_coefficient``). Decks are rendered from the
validated numbers only; no user text ever reaches a deck.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from solver.dem.model.fidelity import PRESETS
from solver.dem.model.switches import PhysicsSwitches
from solver.errors import InputError
from solver.study.load import validation_error_to_input_error
from solver.study.paths import ServerPath

FeedMode = Literal["standing", "lying"]
DumpPolicy = Literal["keep", "final", "none"]

FACTOR_FIELDS = ("rotor_speed_rpm", "forward_speed_m_s", "clearance_cm")


class FeedOptions(BaseModel):
    """How straw arrives: standing stubble (the study's stems) or straw lying on the field."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    mode: FeedMode = "standing"
    stem_density_per_m2: float | None = Field(
        default=None, gt=0.0, le=1e5,
        description="stems per field area; None = parameter set (study: 300) [stems/m2]")
    rooted: bool = Field(
        default=True, description="standing stems are anchored at their root sphere, which "
        "moves with the field, until it has passed under the machine (a standing stem "
        "stands because it is rooted; unrooted stems topple before the blades reach them)")
    max_tilt_deg: float = Field(
        default=10.0, ge=0.0, le=90.0,
        description="standing: largest lean from vertical; lying: largest pitch [deg]")


class RunSpec(BaseModel):
    """One simulation of the chopper. Factors in the study's units (rpm, m/s, cm)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    rotor_speed_rpm: float = Field(gt=0.0, le=6000.0, description="factor A [rpm]")
    forward_speed_m_s: float = Field(gt=0.0, le=5.0, description="factor B [m/s]")
    clearance_cm: float = Field(gt=0.0, le=50.0, description="factor C, blade tip to "
                                "housing [cm]")
    fidelity: str = "smoke"
    seed: int = Field(default=1, ge=0, le=2**31 - 1)
    qualifying_length_mm: float = Field(
        default=100.0, gt=0.0, le=1000.0,
        description="a fragment no longer than this counts as chopped (NY/T 500) [mm]")
    geometry: dict[str, Any] = Field(
        default_factory=dict,
        description="overrides of solver.dem.geometry.ChopperGeometry (metres, degrees); "
        "the clearance is the factor clearance_cm, not an override")
    params_file: ServerPath | None = Field(
        default=None, description="material parameter file (CSV table, YAML or JSON)")
    params: dict[str, float] = Field(
        default_factory=dict, description="material parameter overrides (table names/units)")
    feed: FeedOptions = FeedOptions()
    physics: PhysicsSwitches = PhysicsSwitches()
    simulated_time_s: float | None = Field(
        default=None, gt=0.0, le=60.0, description="override the preset's simulated time")
    time_step_s: float | None = Field(
        default=None, gt=0.0, le=1e-3, description="override the chosen step (refused "
        "above the critical step)")
    cores: int | None = Field(
        default=None, ge=1, le=4096, description="MPI ranks of the run; None = the "
        "preset's (solver/dem/parallel.py splits the chamber's width between them)")
    dumps: DumpPolicy = Field(
        default="final", description="keep: all dump files; final: the last frame only; "
        "none: delete dumps after post-processing")

    @field_validator("fidelity")
    @classmethod
    def _known_fidelity(cls, value: str) -> str:
        if value not in PRESETS:
            raise ValueError(f"no fidelity preset {value!r}; one of {', '.join(PRESETS)}")
        return value

    @field_validator("geometry")
    @classmethod
    def _no_clearance_override(cls, value: dict[str, Any]) -> dict[str, Any]:
        if "clearance_m" in value:
            raise ValueError("give the clearance as the factor clearance_cm, not "
                             "geometry.clearance_m")
        return value

    @property
    def clearance_m(self) -> float:
        return self.clearance_cm / 100.0

    def factors(self) -> dict[str, float]:
        return {name: float(getattr(self, name)) for name in FACTOR_FIELDS}

    def canonical(self) -> dict[str, Any]:
        """The specification as plain JSON (paths as strings), stable key order."""
        return json.loads(self.model_dump_json())

    def key(self) -> str:
        """Hash of the specification: equal specs are the same run (resume, run dirs)."""
        # the ranks change how the run is computed, not what is simulated: runs on 1 and
        # on 2 ranks agree within seed scatter (tests/dem/test_device_mpi.py)
        data = {k: v for k, v in self.canonical().items() if k != "cores"}
        text = json.dumps(data, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def parse_spec(data: Mapping[str, Any]) -> RunSpec:
    """Validate a mapping (CLI, worker payload, study block); problems are one InputError."""
    if not isinstance(data, Mapping):
        raise InputError("a run specification must be a mapping", field="spec")
    try:
        return RunSpec.model_validate(dict(data))
    except ValidationError as err:
        raise validation_error_to_input_error(err) from None
