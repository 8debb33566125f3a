"""Whether a design has runs enough for the model the study asks for.

A design with fewer runs than the model's coefficients cannot fit it: the analysis would
drop the terms it cannot estimate and report a smaller model than asked for. A study that
names its model order is refused up front, before any run is queued, saying both numbers.
"""

from __future__ import annotations

from solver.design.matrix import DesignMatrix
from solver.errors import InputError
from solver.rsm.terms import model_terms
from solver.study.schema import DesignType, ModelOrder, Study


def check_runs_cover_model(study: Study, design: DesignMatrix) -> None:
    """Raise :class:`InputError` on ``model.order`` when the design has too few runs.

    ``auto`` chooses among the orders the design supports, so it is never refused here. An
    adaptive design's runs are its initial batch: what the final fit gets is its budget.
    """
    order = study.model.order
    if order is ModelOrder.auto:
        return
    k = len(study.factors)
    blocks = len(set(int(b) for b in design.block))
    need = len(model_terms(k, order.value)) + max(blocks - 1, 0)
    if study.design.type is DesignType.adaptive:
        budget = study.design.budget or 0
        if budget < need:
            raise InputError(
                f"the adaptive design's budget of {budget} runs is below the {need} "
                f"coefficients of a {order.value} model in {k} factors",
                field="design.budget",
                hint=f"a budget of at least {need}, or a lower model order (or auto)",
            )
        return
    if design.n_runs < need:
        raise InputError(
            f"the design has {design.n_runs} runs, fewer than the {need} coefficients of a "
            f"{order.value} model in {k} factors",
            field="model.order",
            hint="choose a lower model order (or auto), or a design with more runs "
            "(centre points, replicates, a central composite)",
        )
