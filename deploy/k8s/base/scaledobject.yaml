# KEDA scales the simulation workers on the length of the Redis list that is Celery's
# simulation queue (<DEMDOE_QUEUE_PREFIX>.simulation): one worker per waiting run, up to
# maxReplicaCount, none when the queue is empty. Scale-in sends SIGTERM, which hands the
# running point back (worker.yaml).
apiVersion: keda.sh/v1alpha1
kind: ScaledObject
metadata:
  name: demdoe-worker
spec:
  scaleTargetRef:
    name: demdoe-worker
  minReplicaCount: 0
  maxReplicaCount: 20
  pollingInterval: 15
  cooldownPeriod: 300
  triggers:
    - type: redis
      metadata:
        address: demdoe-redis:6379
        listName: demdoe.simulation
        listLength: "1"
