# demdoe's pods take connections only from each other, except the API's HTTP port (from the
# ingress controller and clients).
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: demdoe-internal
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/part-of: demdoe
  policyTypes: ["Ingress"]
  ingress:
    - from:
        - podSelector:
            matchLabels:
              app.kubernetes.io/part-of: demdoe
---
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: demdoe-api-http
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: demdoe-api
  policyTypes: ["Ingress"]
  ingress:
    - ports:
        - port: 8000
