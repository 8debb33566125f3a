# Simulation workers: one run at a time each (concurrency 1), with as many CPUs as a run has
# MPI ranks (the replacement in kustomization.yaml copies DEMDOE_RUN_CORES into the request).
# SIGTERM (a drain, a scale-in) is remapped to Celery's cold shutdown: the running LIGGGHTS
# and all its ranks are ended at once and the unacknowledged message goes back to Redis, so
# another worker runs the point again instead of this pod being killed mid-run at the end
# of its grace period with the run lost until the sweeper notices.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: demdoe-worker
  annotations:
    checkov.io/skip1: CKV_K8S_43=images are pinned by tag in the overlay; a deployment pins digests of its own registry builds
    checkov.io/skip2: CKV_K8S_35=demdoe reads DEMDOE_DATABASE_URL from the environment (store/settings.py); the Secret is its source
spec:
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: demdoe-worker
  template:
    metadata:
      labels:
        app.kubernetes.io/name: demdoe-worker
    spec:
      serviceAccountName: demdoe
      automountServiceAccountToken: false
      terminationGracePeriodSeconds: 60
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: worker
          image: demdoe-worker
          imagePullPolicy: Always
          args: ["demdoe", "worker", "--queues", "simulation", "--concurrency", "1"]
          envFrom:
            - configMapRef:
                name: demdoe-config
          env:
            - name: DEMDOE_DATABASE_URL
              valueFrom:
                secretKeyRef:
                  name: demdoe-database
                  key: url
            - name: REMAP_SIGTERM
              value: SIGQUIT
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
              cpu: "1"
              memory: 2Gi
            limits:
              cpu: "1"
              memory: 8Gi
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
            - name: shm  # OpenMPI's shared-memory transport between the ranks
              mountPath: /dev/shm
      volumes:
        - name: runs
          persistentVolumeClaim:
            claimName: demdoe-runs
        - name: tmp
          emptyDir: {}
        - name: shm
          emptyDir:
            medium: Memory
            sizeLimit: 1Gi
