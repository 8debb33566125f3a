# Exactly one beat: schedules and the sweeper must not run twice. Recreate stops the old pod
# before the new one starts on every rollout.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: demdoe-beat
  annotations:
    checkov.io/skip1: CKV_K8S_43=images are pinned by tag in the overlay; a deployment pins digests of its own registry builds
    checkov.io/skip2: CKV_K8S_35=demdoe reads DEMDOE_DATABASE_URL from the environment (store/settings.py); the Secret is its source
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: demdoe-beat
  template:
    metadata:
      labels:
        app.kubernetes.io/name: demdoe-beat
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
        - name: beat
          image: demdoe-api
          imagePullPolicy: Always
          args: ["demdoe", "beat"]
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
              command: ["sh", "-c", "test -d /proc/1"]
            periodSeconds: 60
          resources:
            requests:
              cpu: 100m
              memory: 256Mi
            limits:
              cpu: 500m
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
