# No pod talks to the Kubernetes API: no token is mounted.
apiVersion: v1
kind: ServiceAccount
metadata:
  name: demdoe
automountServiceAccountToken: false
