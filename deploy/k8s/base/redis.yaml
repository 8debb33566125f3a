# The broker. Messages that matter are also in the database (beat's sweeper re-sends lost
# ones), so Redis keeps nothing on disk.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: demdoe-redis
  annotations:
    checkov.io/skip1: CKV_K8S_43=the official image by tag; a deployment pins the digest it has vetted
    checkov.io/skip2: CKV_K8S_40=the official image runs as its own non-root user (999), whose files it owns
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: demdoe-redis
  template:
    metadata:
      labels:
        app.kubernetes.io/name: demdoe-redis
    spec:
      serviceAccountName: demdoe
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 999
        runAsGroup: 999
        fsGroup: 999
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: redis
          image: redis:7.2-alpine
          imagePullPolicy: Always
          args: ["redis-server", "--save", "", "--appendonly", "no", "--dir", "/tmp"]
          ports:
            - containerPort: 6379
              name: redis
          readinessProbe:
            exec:
              command: ["redis-cli", "ping"]
            periodSeconds: 10
          livenessProbe:
            exec:
              command: ["redis-cli", "ping"]
            periodSeconds: 20
          resources:
            requests:
              cpu: 100m
              memory: 128Mi
            limits:
              cpu: "1"
              memory: 512Mi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: tmp
          emptyDir: {}
---
apiVersion: v1
kind: Service
metadata:
  name: demdoe-redis
spec:
  selector:
    app.kubernetes.io/name: demdoe-redis
  ports:
    - port: 6379
      targetPort: redis
      name: redis
