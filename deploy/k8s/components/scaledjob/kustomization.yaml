# One Kubernetes Job per waiting run instead of a scaled worker Deployment: KEDA's ScaledJob
# starts a Job for each message in Celery's simulation queue; its worker (demdoe worker
# --one-run) takes one run, completes it and exits. A scale-in never stops a running point,
# which suits DEM runs of hours. Replaces the base's worker Deployment and its ScaledObject.
apiVersion: kustomize.config.k8s.io/v1alpha1
kind: Component
resources:
  - scaledjob.yaml
patches:
  - patch: |-
      $patch: delete
      apiVersion: apps/v1
      kind: Deployment
      metadata:
        name: demdoe-worker
  - patch: |-
      $patch: delete
      apiVersion: keda.sh/v1alpha1
      kind: ScaledObject
      metadata:
        name: demdoe-worker
