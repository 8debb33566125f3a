# PostgreSQL inside the cluster, for a deployment without an external one. Leave this
# component out and create the Secret demdoe-database (key url) for an external database.
apiVersion: kustomize.config.k8s.io/v1alpha1
kind: Component
resources:
  - postgres.yaml
