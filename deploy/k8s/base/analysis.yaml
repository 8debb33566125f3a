# The analysis worker: quick fits and reports, never behind hours of simulation.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: demdoe-analysis
  annotations:
    checkov.io/skip1: CKV_K8S_43=images are pinned by tag in the overlay; a deployment pins digests of its own registry builds
    checkov.io/skip2: CKV_K8S_35=demdoe reads DEMDOE_DATABASE_URL from the environment (store/settings.py); the Secret is its source
spec:
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: demdoe-analysis
  template:
    metadata:
      labels:
        app.kubernetes.io/name: demdoe-analysis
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
        - name: analysis
          image: demdoe-api
          imagePullPolicy: Always
          args: ["demdoe", "worker", "--queues", "analysis", "--concurrency", "1"]
          envFrom:
            - configMapRef:
                name: demdoe-config
          env:
            - name: DEMDOE_DATABASE_URL
              valueFrom:
                secretKeyRef:
                  name: demdoe-database
                  key: url
            - name: HOME
              value: /tmp
          livenessProbe:
            exec:
              command: ["sh", "-c", "test -d /proc/1"]
            periodSeconds: 60
          readinessProbe:
            exec:
              command: ["sh", "-c", "test -w /data/runs"]
            periodSeconds: 30
          resources:
            requests:
              cpu: 500m
              memory: 512Mi
            limits:
              cpu: "2"
              memory: 2Gi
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
