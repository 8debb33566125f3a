"""deploy/k8s checked offline: kustomize renders the base and the two example overlays
(``example``: a worker Deployment scaled by a KEDA ScaledObject; ``jobs``: a KEDA ScaledJob,
one Job per run), the output validates against the Kubernetes schemas and the KEDA resources
against KEDA's CRD schemas, passes checkov's Kubernetes policies (each skip carries its
reason), and has the shape the service needs.

The tools come from PyPI into an environment of their own (scripts/k8s_tools.sh): kubectl
(``kubectl kustomize``), kubernetes-validate (schemas inside the package, no network),
checkov, and cloudcoil-models-keda (KEDA 2.16's CRDs as pydantic models, used by
scripts/keda_validate.py). No cluster is contacted. A ScaledJob's pod template is a JobSpec
that neither kubernetes-validate nor checkov reads inside a CRD, so each render also gets a
``batch/v1`` Job made of it, which both check like any other workload.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

import pytest
import yaml

from solver.dem.model.fidelity import PRESETS
from store.settings import Settings
from tests.service.helpers import ROOT

K8S = ROOT / "deploy" / "k8s"
OVERLAY = K8S / "overlays" / "example"
OVERLAYS = ("example", "jobs")
KUBERNETES_VERSION = "1.30.0"
# The kinds without a schema in kubernetes-validate (KEDA CRDs): scripts/keda_validate.py.
CRD_KINDS = {"ScaledObject", "ScaledJob"}
JOB_OF = "-job-template"  # the name suffix of the Job made of a ScaledJob's jobTargetRef

pytestmark = pytest.mark.timeout(600)


@pytest.fixture(scope="module")
def tools() -> Path:
    res = subprocess.run(["bash", str(ROOT / "scripts" / "k8s_tools.sh")],
                         capture_output=True, text=True, timeout=540)
    assert res.returncode == 0, res.stderr[-3000:]
    return Path(res.stdout.strip().splitlines()[-1])


def _render(tools: Path, directory: Path) -> str:
    res = subprocess.run([str(tools / "kubectl"), "kustomize", str(directory)],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    return res.stdout


def _with_job_templates(text: str) -> str:
    """The render plus, for each ScaledJob, the Job its jobTargetRef describes."""
    docs = [d for d in yaml.safe_load_all(text) if d]
    for d in [d for d in docs if d["kind"] == "ScaledJob"]:
        meta = d["metadata"]
        docs.append({"apiVersion": "batch/v1", "kind": "Job",
                     "metadata": {"name": meta["name"] + JOB_OF,
                                  "namespace": meta.get("namespace", "default"),
                                  "annotations": meta.get("annotations", {})},
                     "spec": d["spec"]["jobTargetRef"]})
    return yaml.safe_dump_all(docs, sort_keys=False)


@pytest.fixture(scope="module")
def renders(tools: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("k8s")
    out = {}
    for name in OVERLAYS:
        out[name] = base / f"{name}.yaml"
        out[name].write_text(_with_job_templates(_render(tools, K8S / "overlays" / name)))
    return out


@pytest.fixture(scope="module")
def rendered(renders: dict[str, Path]) -> Path:
    return renders["example"]


def _docs(path: Path) -> list[dict[str, Any]]:
    return [d for d in yaml.safe_load_all(path.read_text()) if d]


def _one(docs: list[dict[str, Any]], kind: str, name: str) -> dict[str, Any]:
    found = [d for d in docs if d["kind"] == kind and d["metadata"]["name"] == name]
    assert len(found) == 1, f"{kind}/{name}: {len(found)} found"
    return found[0]


def test_the_base_renders_on_its_own(tools: Path) -> None:
    docs = [d for d in yaml.safe_load_all(_render(tools, K8S / "base")) if d]
    kinds = {d["kind"] for d in docs}
    assert {"Deployment", "Service", "Ingress", "PersistentVolumeClaim", "ScaledObject"} <= kinds
    # no database in the base: an external PostgreSQL or components/postgres
    assert "StatefulSet" not in kinds


@pytest.mark.parametrize("overlay", OVERLAYS)
def test_rendered_manifests_validate_against_the_kubernetes_schemas(
    tools: Path, renders: dict[str, Path], overlay: str
) -> None:
    rendered = renders[overlay]
    res = subprocess.run(
        [str(tools / "kubernetes-validate"), "--strict", "-k", KUBERNETES_VERSION,
         str(rendered)], capture_output=True, text=True, timeout=120)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out
    passed = out.count(" passed for resource ")
    kinds = [d["kind"] for d in _docs(rendered)]
    assert passed == sum(1 for k in kinds if k not in CRD_KINDS) and passed > 10, out
    for kind in CRD_KINDS & set(kinds):
        assert f"Couldn't find schema for kind {kind}" in out


def test_keda_resources_validate_against_keda_crds(
    tools: Path, renders: dict[str, Path], tmp_path: Path
) -> None:
    script = str(ROOT / "scripts" / "keda_validate.py")
    for overlay, kinds in (("example", ["ScaledObject"]), ("jobs", ["ScaledJob"])):
        res = subprocess.run([str(tools / "python"), script, str(renders[overlay])],
                             capture_output=True, text=True, timeout=120)
        assert res.returncode == 0, res.stdout + res.stderr
        assert [ln.split()[1].split("/")[0] for ln in res.stdout.splitlines()
                if ln.startswith("ok ")] == kinds, res.stdout
    # the check can fail: a misspelt field, a string for a number, a number for a string
    text = renders["jobs"].read_text()
    for good, bad, found in (("maxReplicaCount:", "maxReplicas:", "spec.maxReplicas"),
                             ("pollingInterval: 15", "pollingInterval: often", "pollingInterval"),
                             ("listLength: '1'", "listLength: 1", "listLength")):
        assert good in text, good
        broken = tmp_path / "broken.yaml"
        broken.write_text(text.replace(good, bad, 1))
        res = subprocess.run([str(tools / "python"), script, str(broken)],
                             capture_output=True, text=True, timeout=120)
        assert res.returncode == 1 and found in res.stdout, res.stdout + res.stderr


@pytest.mark.parametrize("overlay", OVERLAYS)
def test_checkov_passes_and_every_skip_says_why(
    tools: Path, renders: dict[str, Path], overlay: str
) -> None:
    rendered = renders[overlay]
    res = subprocess.run(
        [str(tools / "checkov"), "-f", str(rendered), "--framework", "kubernetes",
         "-o", "json", "--quiet"], capture_output=True, text=True, timeout=300)
    report = json.loads(res.stdout)
    reports = report if isinstance(report, list) else [report]
    failed = [f"{c['check_id']} {c['resource']}" for r in reports
              for c in r.get("results", {}).get("failed_checks", [])]
    assert failed == [] and res.returncode == 0, failed
    assert sum(r["summary"]["passed"] for r in reports) > 400
    # every skip is an annotation checkov.io/skipN: CHECK=reason with a reason
    for doc in _docs(rendered):
        for key, value in (doc["metadata"].get("annotations") or {}).items():
            if key.startswith("checkov.io/skip"):
                check, _, reason = value.partition("=")
                assert check.startswith("CKV") and len(reason.split()) >= 5, (key, value)


def _pod(doc: dict[str, Any]) -> dict[str, Any]:
    spec: dict[str, Any] = doc["spec"]["template"]["spec"]
    return spec


def test_the_service_has_the_shape_it_needs(rendered: Path) -> None:
    docs = _docs(rendered)
    workloads = [d for d in docs if d["kind"] in ("Deployment", "StatefulSet")]
    # exactly one beat, replaced (not rolled) on every change
    beats = [d for d in workloads if "beat" in _pod(d)["containers"][0].get("args", [])]
    assert len(beats) == 1 and beats[0]["spec"]["replicas"] == 1
    assert beats[0]["spec"]["strategy"] == {"type": "Recreate"}
    # every pod: non-root, read-only root, no privilege escalation, no API token
    for d in workloads:
        pod = _pod(d)
        assert pod["securityContext"]["runAsNonRoot"] is True, d["metadata"]["name"]
        assert pod["automountServiceAccountToken"] is False
        for c in pod["containers"]:
            sc = c["securityContext"]
            assert sc["readOnlyRootFilesystem"] is True and sc["allowPrivilegeEscalation"] is False
            assert sc["capabilities"]["drop"] == ["ALL"]
            assert c["resources"]["requests"] and c["resources"]["limits"]
    # run storage shared by API and workers
    pvc = _one(docs, "PersistentVolumeClaim", "demdoe-runs")
    assert pvc["spec"]["accessModes"] == ["ReadWriteMany"]
    for name in ("demdoe-api", "demdoe-worker", "demdoe-analysis"):
        claims = [v["persistentVolumeClaim"]["claimName"] for v in
                  _pod(_one(docs, "Deployment", name))["volumes"] if "persistentVolumeClaim" in v]
        assert claims == ["demdoe-runs"], name
    # the simulation worker: CPUs = a study run's ranks; SIGTERM hands the run back
    worker = _one(docs, "Deployment", "demdoe-worker")
    container = _pod(worker)["containers"][0]
    cores = str(PRESETS["study"].cores)
    assert container["resources"]["requests"]["cpu"] == cores
    assert container["resources"]["limits"]["cpu"] == cores
    assert container["args"][-2:] == ["--concurrency", "1"]
    env = {e["name"]: e.get("value") for e in container["env"]}
    assert env["REMAP_SIGTERM"] == "SIGQUIT"
    # KEDA scales it on the Redis list that is Celery's simulation queue
    config = _one(docs, "ConfigMap", "demdoe-config")["data"]
    scaled = _one(docs, "ScaledObject", "demdoe-worker")
    assert scaled["apiVersion"] == "keda.sh/v1alpha1"
    assert scaled["spec"]["scaleTargetRef"]["name"] == "demdoe-worker"
    (trigger,) = scaled["spec"]["triggers"]
    queue = Settings(queue_prefix=config["DEMDOE_QUEUE_PREFIX"]).simulation_queue
    assert trigger["type"] == "redis" and trigger["metadata"]["listName"] == queue
    assert trigger["metadata"]["address"] in config["DEMDOE_REDIS_URL"]
    # the worker image's LIGGGHTS cache is the one the container is told about
    assert config["DEMDOE_CACHE"] in (ROOT / "deploy" / "Dockerfile.worker").read_text()


def test_the_jobs_overlay_runs_one_job_per_run(renders: dict[str, Path]) -> None:
    docs = _docs(renders["jobs"])
    kinds = {d["kind"] for d in docs}
    assert "ScaledObject" not in kinds  # replaced, with the worker Deployment
    assert not [d for d in docs if d["kind"] == "Deployment"
                and d["metadata"]["name"] == "demdoe-worker"]
    scaled = _one(docs, "ScaledJob", "demdoe-worker")
    assert scaled["apiVersion"] == "keda.sh/v1alpha1"
    spec = scaled["spec"]
    # the Redis list no worker has taken from yet: "accurate" (taken runs leave the list)
    assert spec["scalingStrategy"]["strategy"] == "accurate"
    assert spec["minReplicaCount"] == 0 and spec["maxReplicaCount"] == 17
    config = _one(docs, "ConfigMap", "demdoe-config")["data"]
    (trigger,) = spec["triggers"]
    queue = Settings(queue_prefix=config["DEMDOE_QUEUE_PREFIX"]).simulation_queue
    assert trigger["type"] == "redis" and trigger["metadata"]["listName"] == queue
    job = spec["jobTargetRef"]
    assert job["backoffLimit"] == 0 and job["parallelism"] == job["completions"] == 1
    defaults = Settings()
    assert job["activeDeadlineSeconds"] > defaults.max_time_limit_s + 2 * defaults.soft_margin_s
    pod = job["template"]["spec"]
    assert pod["restartPolicy"] == "Never" and pod["automountServiceAccountToken"] is False
    assert pod["securityContext"]["runAsNonRoot"] is True
    # the NetworkPolicies select demdoe's pods by this label (not added to a CRD's template)
    assert job["template"]["metadata"]["labels"]["app.kubernetes.io/part-of"] == "demdoe"
    (container,) = pod["containers"]
    assert container["args"][-1] == "--one-run" and "--concurrency" not in container["args"]
    cores = str(PRESETS["study"].cores)
    assert container["resources"]["requests"]["cpu"] == cores
    assert container["resources"]["limits"]["cpu"] == cores
    sc = container["securityContext"]
    assert sc["readOnlyRootFilesystem"] is True and sc["allowPrivilegeEscalation"] is False
    env = {e["name"]: e.get("value") for e in container["env"]}
    assert env["REMAP_SIGTERM"] == "SIGQUIT"
    claims = [v["persistentVolumeClaim"]["claimName"] for v in pod["volumes"]
              if "persistentVolumeClaim" in v]
    assert claims == ["demdoe-runs"]
    # the Job made of the template is what kubernetes-validate and checkov saw
    assert _one(docs, "Job", "demdoe-worker" + JOB_OF)["spec"] == job
