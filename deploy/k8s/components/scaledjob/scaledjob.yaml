# KEDA's ScaledJob on the Redis list that is Celery's simulation queue
# (<DEMDOE_QUEUE_PREFIX>.simulation): one Job per waiting run, up to maxReplicaCount at once.
# "accurate": a run taken by a worker leaves the list (Celery moves it to its unacked
# messages), so the list length is the runs no Job has taken yet.
# The Job's pod is the simulation worker of base/worker.yaml with --one-run; its CPUs are a
# run's MPI ranks (components/run-cores). A worker that dies leaves its run to Redis's
# redelivery and the lease sweeper (backoffLimit 0: no second pod for the same message).
# activeDeadlineSeconds sits above DEMDOE_MAX_TIME_LIMIT_S (6 h) plus the Celery margins.
apiVersion: keda.sh/v1alpha1
kind: ScaledJob
metadata:
  name: demdoe-worker
  annotations:
    checkov.io/skip1: CKV_K8S_43=images are pinned by tag in the overlay; a deployment pins digests of its own registry builds
    checkov.io/skip2: CKV_K8S_35=demdoe reads DEMDOE_DATABASE_URL from the environment (store/settings.py); the Secret is its source
spec:
  pollingInterval: 15
  minReplicaCount: 0
  maxReplicaCount: 20
  successfulJobsHistoryLimit: 5
  failedJobsHistoryLimit: 5
  scalingStrategy:
    strategy: accurate
  jobTargetRef:
    parallelism: 1
    completions: 1
    backoffLimit: 0
    activeDeadlineSeconds: 22000
    ttlSecondsAfterFinished: 3600
    template:
      metadata:
        labels:
          app.kubernetes.io/name: demdoe-worker
          app.kubernetes.io/part-of: demdoe
      spec:
        restartPolicy: Never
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
            args: ["demdoe", "worker", "--queues", "simulation", "--one-run"]
            envFrom:
              - configMapRef:
                  name: demdoe-config
            env:
              - name: DEMDOE_DATABASE_URL
                valueFrom:
                  secretKeyRef:
                    name: demdoe-database
                    key: url
              - name: REMAP_SIGTERM  # a drained node: the run goes back to Redis at once
                value: SIGQUIT
              - name: HOME
                value: /tmp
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
  triggers:
    - type: redis
      metadata:
        address: demdoe-redis:6379
        listName: demdoe.simulation
        listLength: "1"
