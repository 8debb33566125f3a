"""Assemble and write the self-contained HTML report of a study.

The renderer takes plain documents (the analysis and optimisation JSON contracts) plus the
fitted models, not the analysis objects, so the API can render a report from stored JSON
and the same code serves the CLI. It never recomputes statistics; it only evaluates models
on grids for the graphs.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Mapping
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from solver import __version__
from solver.optimize.surrogate import Surrogate
from solver.report.access import get_mapping, mapping
from solver.report.header import design_summary, header
from solver.report.labels import response_display
from solver.report.optimization_section import optimization_section
from solver.report.page import contents, page
from solver.report.response_section import response_section
from solver.study.schema import Study

Desirability = Callable[[NDArray[np.float64]], NDArray[np.float64]]


def report_html(
    study: Study,
    analysis: Mapping[str, Any],
    models: Mapping[str, Surrogate],
    optimization: Mapping[str, Any] | None,
    *,
    desirability: Desirability | None = None,
    generated: datetime | None = None,
    discrepancy: Mapping[str, Any] | None = None,
) -> str:
    """The report as one HTML string (for the API to serve without touching disk).

    ``desirability`` maps coded points (n, k) to the overall D (n,); without it the
    desirability maps are left out. ``generated`` defaults to now (local time).
    ``discrepancy`` (a ``demdoe.discrepancy/1`` document) adds its section at the end.
    """
    when = generated or datetime.now().astimezone()
    docs = get_mapping(analysis, "responses") or {}
    names = [r.name for r in study.responses if r.name in docs]
    names += [n for n in docs if n not in names and isinstance(n, str)]
    opt = _as_mapping(optimization)

    toc: list[tuple[str, str]] = [("design", "Design summary")]
    sections = [design_summary(study, analysis)]
    for n, name in enumerate(names, start=1):
        doc = mapping(docs[name]) or {}
        anchor = f"response-{n}"
        toc.append((anchor, f"Response {n}: {response_display(study, name, doc.get('unit'))}"))
        sections.append(response_section(study, anchor, n, name, doc, models.get(name)))
    if opt is not None:
        toc.append(("optimization", "Optimization"))
        sections.append(optimization_section(study, opt, desirability))
    if discrepancy is not None:
        from solver.report.discrepancy_section import ANCHOR, discrepancy_section

        toc.append((ANCHOR, "Simulation against measurement"))
        sections.append(discrepancy_section(study, discrepancy))
    return page(
        f"{study.name}: demdoe report",
        header(study, when) + contents(toc),
        sections,
        f"demdoe {__version__}. Statistics as computed by the analysis; graphs evaluate the "
        "fitted models.",
    )


def render_report(
    study: Study,
    analysis: Mapping[str, Any],
    models: Mapping[str, Surrogate],
    optimization: Mapping[str, Any] | None,
    path: str | os.PathLike[str],
    *,
    desirability: Desirability | None = None,
    generated: datetime | None = None,
    discrepancy: Mapping[str, Any] | None = None,
) -> Path:
    """Write the report to ``path`` and return it; see :func:`report_html`.

    Written to a temporary file and renamed, so a report that fails half way never leaves a
    truncated file where a previous good one was.
    """
    html = report_html(study, analysis, models, optimization, desirability=desirability,
                       generated=generated, discrepancy=discrepancy)
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", dir=target.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(html)
        # mkstemp creates the file private (0600); a report is meant to be shared
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def _as_mapping(optimization: object) -> Mapping[str, Any] | None:
    """The optimisation document; a result object with ``to_dict`` is accepted too."""
    if optimization is None:
        return None
    to_dict = getattr(optimization, "to_dict", None)
    if callable(to_dict):
        optimization = to_dict()
    return mapping(optimization)
