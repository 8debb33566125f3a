"""Check rendered KEDA resources (ScaledObject, ScaledJob) against KEDA's CRD schemas.

Run with the Python of scripts/k8s_tools.sh's environment, which has cloudcoil-models-keda
(pydantic models generated from KEDA 2.16's CRDs; PyPI):

    python scripts/keda_validate.py RENDERED.yaml

Why a script of our own: kubernetes-validate knows only Kubernetes' own kinds. The models
check types, required fields and enumerations, but ignore unknown fields, so a misspelt one
(``maxReplicas``) would pass: every field of the manifest must also come back when the
validated model is written out again (a round trip), or it is reported as unknown. Prints one
line per resource; exit 1 if any is wrong, 2 on bad usage.

A ScaledJob's ``spec.jobTargetRef`` is a Kubernetes ``batch/v1`` JobSpec: it is checked here
as a stub only, and whole by kubernetes-validate (Kubernetes' own schema, strict) as a Job
made of it (tests/service/test_k8s.py). Why: the generated models cannot take a resource
quantity of bare digits (``cpu: "32"``): their int-or-string union carries the quantity
pattern on the int branch too, and pydantic raises TypeError applying it.
"""

from __future__ import annotations

import copy
import sys
from typing import Any

import yaml
from cloudcoil.models.keda import v1alpha1
from pydantic import ValidationError

KINDS = {"ScaledObject": v1alpha1.ScaledObject, "ScaledJob": v1alpha1.ScaledJob}


def _unknown(given: Any, kept: Any, path: str) -> list[str]:
    """Paths of ``given`` that the validated model ``kept`` does not have."""
    if isinstance(given, dict):
        if not isinstance(kept, dict):
            return [path or "."]
        out: list[str] = []
        for key, value in given.items():
            where = f"{path}.{key}" if path else str(key)
            out += [where] if key not in kept else _unknown(value, kept[key], where)
        return out
    if isinstance(given, list):
        if not isinstance(kept, list) or len(kept) != len(given):
            return [path]
        return [p for i, (g, k) in enumerate(zip(given, kept, strict=True))
                for p in _unknown(g, k, f"{path}[{i}]")]
    return []


def check(doc: dict[str, Any]) -> list[str]:
    model = KINDS[doc["kind"]]
    if doc["kind"] == "ScaledJob" and isinstance(doc.get("spec", {}).get("jobTargetRef"), dict):
        doc = copy.deepcopy(doc)
        doc["spec"]["jobTargetRef"] = {"template": {}}  # a JobSpec: checked as a Job
    try:
        kept = model.model_validate(doc).model_dump(by_alias=True, exclude_unset=True,
                                                    mode="json")
    except ValidationError as err:
        return [f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in err.errors()]
    return [f"{p}: unknown field" for p in _unknown(doc, kept, "")]


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        sys.stderr.write("usage: keda_validate.py RENDERED.yaml\n")
        return 2
    with open(argv[0], encoding="utf-8") as f:
        docs = [d for d in yaml.safe_load_all(f) if d and d.get("kind") in KINDS]
    bad = 0
    for doc in docs:
        name = f"{doc['kind']}/{doc.get('metadata', {}).get('name')}"
        problems = check(doc)
        bad += bool(problems)
        print(f"{'FAIL' if problems else 'ok'} {name}" + "".join(f"\n  {p}" for p in problems))
    print(f"{len(docs)} KEDA resource(s), {bad} failed")
    return 1 if bad or not docs else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
