# Run directories and reports, written by workers and read by the API: shared by every pod,
# so the access mode is ReadWriteMany (NFS, CephFS, EFS, Azure Files ...).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: demdoe-runs
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 200Gi
