# demdoe on Kubernetes: the service without its database (add components/postgres, or point
# DEMDOE_DATABASE_URL at an external PostgreSQL). docs/cluster.md explains each part.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
labels:
  - pairs:
      app.kubernetes.io/part-of: demdoe
    includeSelectors: false
    includeTemplates: true
resources:
  - serviceaccount.yaml
  - config.yaml
  - runs-volume.yaml
  - redis.yaml
  - api.yaml
  - worker.yaml
  - analysis.yaml
  - beat.yaml
  - scaledobject.yaml
  - networkpolicy.yaml
