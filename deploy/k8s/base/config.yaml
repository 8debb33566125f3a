# Settings every demdoe process reads (store/settings.py). The database URL is a Secret
# (demdoe-database, key url): components/postgres makes one, or the overlay supplies it.
apiVersion: v1
kind: ConfigMap
metadata:
  name: demdoe-config
data:
  DEMDOE_REDIS_URL: redis://demdoe-redis:6379/0
  DEMDOE_RUNS_ROOT: /data/runs
  # where the worker image keeps its LIGGGHTS builds (read-only at run time)
  DEMDOE_CACHE: /opt/demdoe/cache
  DEMDOE_QUEUE_PREFIX: demdoe
---
# The shape of one run, read by kustomize only: components/run-cores copies DEMDOE_RUN_CORES
# (the MPI ranks of the study's runs: the fidelity's cores, solver/dem/model/fidelity.py, or
# the study's simulation.run.cores) into the simulation worker's CPU request and limit.
apiVersion: v1
kind: ConfigMap
metadata:
  name: demdoe-run-shape
  annotations:
    config.kubernetes.io/local-config: "true"
data:
  DEMDOE_RUN_CORES: "1"
