"""The ``simulation`` block of a study: how its design points become simulation runs.

``Study.simulation`` is a free mapping in the study schema (the core must not depend on the
DEM model); this model validates it when a study is to be simulated:

    simulation:
      fidelity: bench
      responses: {chopping_rate: chopping_rate_pct, throwing_cv: throwing_cv_pct}
      factors: {rotor_speed: rotor_speed_rpm}      # optional; default by factor name
      run: {seed: 3, physics: {air_drag: {enabled: true}}}   # any other RunSpec field

``run.seed`` is the study's seed: each run's own is drawn from it and the run's name
(:func:`solver.backends.liggghts.run_seed`), so replicated points are independent trials.

Every study response must map to a numeric simulation output and every factor to one of
the three factor fields of the run specification.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from solver.dem.model.fidelity import PRESETS
from solver.dem.model.spec import FACTOR_FIELDS, RunSpec, parse_spec
from solver.errors import InputError
from solver.study.load import validation_error_to_input_error
from solver.study.schema import Study

OUTPUTS = ("chopping_rate_pct", "throwing_cv_pct", "throwing_cv_width_pct", "torque_mean_nm",
           "torque_peak_nm", "power_mean_w", "power_peak_w", "bonds_broken",
           "straw_mass_in_kg", "residence_time_mean_s", "straw_blade_force_mean_n",
           "straw_kinetic_energy_peak_j", "retained_growth_kg_s")
"""Numeric simulation outputs a study response may be mapped to."""
DEFAULT_FACTORS = {"rotor_speed": "rotor_speed_rpm", "forward_speed": "forward_speed_m_s",
                   "clearance": "clearance_cm"}


class SimulationBlock(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    backend: Literal["liggghts"] = "liggghts"
    fidelity: str = "bench"
    responses: dict[str, str] = Field(min_length=1)
    factors: dict[str, str] = Field(default_factory=dict)
    run: dict[str, Any] = Field(default_factory=dict)

    @field_validator("fidelity")
    @classmethod
    def _fidelity(cls, v: str) -> str:
        if v not in PRESETS:
            raise ValueError(f"no fidelity preset {v!r}; one of {', '.join(PRESETS)}")
        return v

    @field_validator("responses")
    @classmethod
    def _outputs(cls, v: dict[str, str]) -> dict[str, str]:
        bad = sorted(o for o in v.values() if o not in OUTPUTS)
        if bad:
            raise ValueError(f"unknown simulation outputs {bad}; known: {', '.join(OUTPUTS)}")
        return v


def simulation_block(study: Study, fidelity: str | None = None) -> SimulationBlock:
    """Validate the study's block against the study (fields as ``simulation.<...>``)."""
    if study.simulation is None:
        raise InputError("the study has no simulation block", field="simulation",
                         hint='add simulation: {fidelity: bench, responses: {<response>: '
                         'chopping_rate_pct, ...}}')
    data = dict(study.simulation)
    if fidelity is not None:
        data["fidelity"] = fidelity
    try:
        block = SimulationBlock.model_validate(data)
    except ValidationError as err:
        problem = validation_error_to_input_error(err)
        problem.field = f"simulation.{problem.field}"
        raise problem from None
    names = {r.name for r in study.responses}
    unknown = sorted(set(block.responses) - names)
    missing = sorted(names - set(block.responses))
    if unknown or missing:
        raise InputError(f"responses not in the study {unknown}, study responses without an "
                         f"output {missing}", field="simulation.responses")
    mapping = factor_map(study, block)
    targets = list(mapping.values())
    if len(set(targets)) != len(targets):
        raise InputError(f"two factors map to the same simulation field: {sorted(targets)}",
                         field="simulation.factors")
    if "fidelity" in block.run:
        raise InputError("fidelity is set by the block, not by run",
                         field="simulation.run.fidelity")
    for key in FACTOR_FIELDS:
        # a field the design varies must not be fixed too; one it does not vary (a study
        # that holds the clearance constant) must be fixed in run
        if key in targets and key in block.run:
            raise InputError(f"{key} is varied by the design, so run must not set it",
                             field=f"simulation.run.{key}")
        if key not in targets and key not in block.run:
            raise InputError(f"no factor varies {key}, so run must fix it",
                             field=f"simulation.run.{key}",
                             hint=f"e.g. run: {{{key}: <value>}}")
    return block


def factor_map(study: Study, block: SimulationBlock) -> dict[str, str]:
    out: dict[str, str] = {}
    for f in study.factors:
        target = block.factors.get(f.name, DEFAULT_FACTORS.get(f.name))
        if target not in FACTOR_FIELDS:
            raise InputError(f"factor {f.name} has no simulation field", field=
                             f"simulation.factors.{f.name}",
                             hint=f"one of {', '.join(FACTOR_FIELDS)}")
        out[f.name] = target
    return out


def point_spec(study: Study, block: SimulationBlock, actual: dict[str, float]) -> RunSpec:
    """The run specification of one design point (factor name -> actual value)."""
    mapping = factor_map(study, block)
    data = {**block.run, "fidelity": block.fidelity,
            **{mapping[name]: value for name, value in actual.items()}}
    try:
        return parse_spec(data)
    except InputError as err:
        err.field = f"simulation.run.{err.field}" if err.field else "simulation.run"
        raise
