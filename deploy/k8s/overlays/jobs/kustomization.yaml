# The example deployment (overlays/example) with one Kubernetes Job per run: KEDA's ScaledJob
# (components/scaledjob) instead of the scaled worker Deployment, for long DEM runs that a
# scale-in must never stop. Study-fidelity runs (32 MPI ranks each), in-cluster PostgreSQL.
#   kubectl apply -k deploy/k8s/overlays/jobs
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: demdoe
resources:
  - namespace.yaml
  - ../../base
components:
  - ../../components/postgres
  - ../../components/scaledjob
  - ../../components/run-cores  # after scaledjob: it sets the Job pod's CPUs
images:
  - name: demdoe-api
    newName: registry.example.org/demdoe/api
    newTag: "0.1.0"
  - name: demdoe-worker
    newName: registry.example.org/demdoe/worker
    newTag: "0.1.0"
patches:
  - target:
      kind: ScaledJob
      name: demdoe-worker
    patch: |-
      - op: replace
        path: /spec/maxReplicaCount
        value: 17
# The database's credentials: generated here for the example only (as overlays/example).
configMapGenerator:
  - name: demdoe-run-shape
    behavior: merge
    literals:
      - DEMDOE_RUN_CORES=32
secretGenerator:
  - name: demdoe-postgres
    envs:
      - postgres.env
  - name: demdoe-database
    envs:
      - database.env
generatorOptions:
  disableNameSuffixHash: true
