"""One pipeline: the service's report (the analysis worker's) has the same sections as the
CLI's, the overall desirability's maps included."""

from __future__ import annotations

import re
from pathlib import Path

from solver import pipeline
from solver.cli.commands import write_report
from solver.data import read_results
from solver.study import load_study
from tests.service.helpers import EXAMPLES
from worker.tasks import _analyse_and_report


def _sections(path: Path) -> list[str]:
    html = path.read_text(encoding="utf-8")
    heads = re.findall(r"<h[23][^>]*>(.*?)</h[23]>", html)
    return [re.sub(r"<[^>]+>", "", h).strip() for h in heads]


def test_the_service_report_has_the_cli_report_sections(tmp_path: Path) -> None:
    study = load_study(EXAMPLES / "reference_study.yaml")
    table = read_results(EXAMPLES / "reference_bbd_results.csv", study)
    service = tmp_path / "service.html"
    doc = _analyse_and_report(study, table, service)
    analysis = pipeline.analyze(study, table)
    cli = tmp_path / "cli.html"
    fitted = pipeline.analysis_document(study, analysis)
    opt = {k: v for k, v in doc.items() if k not in fitted}  # the worker's optimum, reused
    write_report(cli, study, analysis, {**fitted, **opt}, opt, table)
    assert _sections(service) == _sections(cli)
    assert "Desirability maps" in _sections(service)
    for path in (service, cli):
        html = path.read_text(encoding="utf-8")
        assert "No desirability function was supplied" not in html
        assert html.count("desirability map") >= 3  # one map per factor pair
    assert doc["schema"] == pipeline.SCHEMA_VERSION
