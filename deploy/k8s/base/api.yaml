apiVersion: apps/v1
kind: Deployment
metadata:
  name: demdoe-api
  annotations:
    checkov.io/skip1: CKV_K8S_43=images are pinned by tag in the overlay; a deployment pins digests of its own registry builds
    checkov.io/skip2: CKV_K8S_35=demdoe reads DEMDOE_DATABASE_URL from the environment (store/settings.py); the Secret is its source
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: demdoe-api
  template:
    metadata:
      labels:
        app.kubernetes.io/name: demdoe-api
    spec:
      serviceAccountName: demdoe
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: api
          image: demdoe-api
          imagePullPolicy: Always
          args: ["demdoe", "serve", "--host", "0.0.0.0", "--port", "8000"]
          envFrom:
            - configMapRef:
                name: demdoe-config
          env:
            - name: DEMDOE_DATABASE_URL
              valueFrom:
                secretKeyRef:
                  name: demdoe-database
                  key: url
            - name: DEMDOE_REQUIRE_SOLVER
              value: "false"
          ports:
            - containerPort: 8000
              name: http
          readinessProbe:
            httpGet:
              path: /ready
              port: http
            periodSeconds: 10
          livenessProbe:
            httpGet:
              path: /health
              port: http
            periodSeconds: 20
          resources:
            requests:
              cpu: 250m
              memory: 256Mi
            limits:
              cpu: "1"
              memory: 1Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: runs
              mountPath: /data/runs
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: runs
          persistentVolumeClaim:
            claimName: demdoe-runs
        - name: tmp
          emptyDir: {}
---
apiVersion: v1
kind: Service
metadata:
  name: demdoe-api
spec:
  selector:
    app.kubernetes.io/name: demdoe-api
  ports:
    - port: 80
      targetPort: http
      name: http
---
apiVersion: networking.k8s.io/v1
kind: Ingress
metadata:
  name: demdoe-api
spec:
  rules:
    - host: demdoe.example.org
      http:
        paths:
          - path: /
            pathType: Prefix
            backend:
              service:
                name: demdoe-api
                port:
                  name: http
