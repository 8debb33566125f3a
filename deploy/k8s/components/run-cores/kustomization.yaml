# A run's cores become the simulation worker's CPU request and limit (one run per worker):
# the worker Deployment's, or the pod of components/scaledjob's Job (list that component
# before this one).
apiVersion: kustomize.config.k8s.io/v1alpha1
kind: Component
replacements:
  - source:
      kind: ConfigMap
      name: demdoe-run-shape
      fieldPath: data.DEMDOE_RUN_CORES
    targets:
      - select:
          kind: Deployment
          name: demdoe-worker
        fieldPaths:
          - spec.template.spec.containers.[name=worker].resources.requests.cpu
          - spec.template.spec.containers.[name=worker].resources.limits.cpu
      - select:
          kind: ScaledJob
          name: demdoe-worker
        fieldPaths:
          - spec.jobTargetRef.template.spec.containers.[name=worker].resources.requests.cpu
          - spec.jobTargetRef.template.spec.containers.[name=worker].resources.limits.cpu
