"""Re-optimise a finished study with new criteria, in place: no clone, no runs repeated.

A study's optimum is computed by its analysis from the document's responses (goal, limits,
target, weights, importance) and its optimizer block (desirability or NSGA-II, and their
search settings). Changing only those keeps the design and the runs' results valid, so the
study is analysed again from the runs it has: the document's criteria and optimizer
settings are replaced (checked as a new document is), the study goes back to ``analysing``,
and the analysis worker writes a new analysis that ``GET /studies/{id}/analysis`` then
returns (the earlier analyses stay stored). Anything else in the document (a response's
name, unit or column, the factors, the design, the optimizer's linear constraints) is not
changed this way; that is a clone.
"""

from __future__ import annotations

import copy

from fastapi import APIRouter, HTTPException, status
from pydantic import BaseModel, ConfigDict, Field

from api import documents
from api.access import owned_study
from api.deps import PrincipalDep, SessionDep, SettingsDep, TasksDep
from api.params import StudyId
from api.routes.studies import study_out
from api.routing import AuthFirstRoute
from api.schemas import StudyOut
from solver.errors import InputError
from solver.study.schema import Compromise, Goal, Identifier, OptimizerMethod
from store import runs as run_store
from store.dispatch import enqueue_analysis

router = APIRouter(prefix="/studies", tags=["studies"], route_class=AuthFirstRoute)


class Criterion(BaseModel):
    """One response's optimisation criteria; a field left out keeps its value, ``null``
    clears an optional one."""

    model_config = ConfigDict(extra="forbid")
    name: Identifier = Field(description="the response, by its name in the study")
    goal: Goal | None = None
    lower: float | None = None
    upper: float | None = None
    target: float | None = None
    weight: float | None = Field(default=None, ge=0.1, le=10.0)
    weight_upper: float | None = Field(default=None, ge=0.1, le=10.0)
    importance: int | None = Field(default=None, ge=1, le=5)


class OptimizerChange(BaseModel):
    """The optimizer's search settings to change; a field left out keeps its value, ``null``
    restores the default. Their limits are the document's (``optimizer.population`` and so
    on), checked when the changed document is."""

    model_config = ConfigDict(extra="forbid")
    method: OptimizerMethod | None = None
    starts: int | None = None
    top: int | None = None
    seed: int | None = None
    population: int | None = Field(default=None, description="NSGA-II's population")
    generations: int | None = Field(default=None, description="NSGA-II's generations")
    compromise: Compromise | None = Field(
        default=None, description="how NSGA-II's compromise is chosen from the Pareto set")


class CriteriaIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    responses: list[Criterion] = Field(min_length=1, max_length=64)
    optimizer: OptimizerChange | None = Field(
        default=None, description="e.g. {method: nsga2, population: 40, generations: 50}")


_REQUIRED = ("goal", "weight", "importance")  # schema defaults: null is no value for these


@router.post(
    "/{study_id}/criteria",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=StudyOut,
    summary="Re-optimise with new criteria: analysed again from its runs, not cloned",
)
def reoptimise(
    study_id: StudyId,
    body: CriteriaIn,
    who: PrincipalDep,
    session: SessionDep,
    settings: SettingsDep,
    tasks: TasksDep,
) -> StudyOut:
    row = owned_study(session, who, study_id)
    doc = copy.deepcopy(row.document)
    responses = doc.get("responses") or []
    index = {r.get("name"): i for i, r in enumerate(responses)}
    for k, c in enumerate(body.responses):
        i = index.get(c.name)
        if i is None:
            raise InputError(f"the study has no response {c.name!r}",
                             field=f"responses.{k}.name",
                             hint="one of " + ", ".join(str(n) for n in index))
        for key, value in c.model_dump(exclude={"name"}, exclude_unset=True).items():
            if value is None and key in _REQUIRED:
                continue
            responses[i][key] = value.value if isinstance(value, Goal) else value
    if body.optimizer is not None:
        optimizer = doc.setdefault("optimizer", {})
        for key, value in body.optimizer.model_dump(mode="json", exclude_unset=True).items():
            if value is None:
                optimizer.pop(key, None)  # the schema's default
            else:
                optimizer[key] = value
    study = documents.parse(doc, settings)  # 422 naming the field, e.g. responses.0.upper
    if not run_store.reopen_analysis(session, study_id):
        raise HTTPException(
            status.HTTP_409_CONFLICT,
            detail={"field": "state",
                    "message": f"the study is {row.state}; only a done or stopped study is "
                               "re-optimised", "hint": "wait for it to finish"},
        )
    row.document = study.model_dump(mode="json", exclude_defaults=False)
    session.commit()  # the worker must read the new criteria
    enqueue_analysis(tasks, settings, study_id)
    session.refresh(row)
    return study_out(session, row)
