# An example deployment: study-fidelity runs (32 MPI ranks each) in namespace demdoe, the
# in-cluster PostgreSQL, the API at demdoe.example.org. Copy it and change what differs:
#   kubectl apply -k deploy/k8s/overlays/example
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: demdoe
resources:
  - namespace.yaml
  - ../../base
components:
  - ../../components/postgres
  - ../../components/run-cores
images:
  - name: demdoe-api
    newName: registry.example.org/demdoe/api
    newTag: "0.1.0"
  - name: demdoe-worker
    newName: registry.example.org/demdoe/worker
    newTag: "0.1.0"
patches:
  - target:
      kind: ScaledObject
      name: demdoe-worker
    patch: |-
      - op: replace
        path: /spec/maxReplicaCount
        value: 17
# The database's credentials: generated here for the example only; a real deployment keeps
# them out of the repository (sealed secrets, an external secret store).
# The study fidelity's 32 ranks per run (solver/dem/model/fidelity.py): each simulation worker
# requests 32 CPUs (components/run-cores).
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
