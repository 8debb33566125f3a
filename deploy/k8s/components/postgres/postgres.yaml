apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: demdoe-postgres
  annotations:
    checkov.io/skip1: CKV_K8S_43=the official image by tag; a deployment pins the digest it has vetted
    checkov.io/skip2: CKV_K8S_40=the official image runs as its own non-root user (70), which must own the data directory
    checkov.io/skip3: CKV_K8S_35=the official image reads POSTGRES_PASSWORD from the environment
spec:
  serviceName: demdoe-postgres
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: demdoe-postgres
  template:
    metadata:
      labels:
        app.kubernetes.io/name: demdoe-postgres
        app.kubernetes.io/part-of: demdoe
    spec:
      serviceAccountName: demdoe
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 70
        runAsGroup: 70
        fsGroup: 70
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: postgres
          image: postgres:15-alpine
          imagePullPolicy: Always
          env:
            - name: POSTGRES_USER
              value: demdoe
            - name: POSTGRES_DB
              value: demdoe
            - name: POSTGRES_PASSWORD
              valueFrom:
                secretKeyRef:
                  name: demdoe-postgres
                  key: password
            - name: PGDATA
              value: /var/lib/postgresql/data/pgdata
          ports:
            - containerPort: 5432
              name: postgres
          readinessProbe:
            exec:
              command: ["pg_isready", "-U", "demdoe"]
            periodSeconds: 10
          livenessProbe:
            exec:
              command: ["pg_isready", "-U", "demdoe"]
            periodSeconds: 30
          resources:
            requests:
              cpu: 250m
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
            - name: data
              mountPath: /var/lib/postgresql/data
            - name: run
              mountPath: /var/run/postgresql
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: run
          emptyDir: {}
        - name: tmp
          emptyDir: {}
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 20Gi
---
apiVersion: v1
kind: Service
metadata:
  name: demdoe-postgres
spec:
  selector:
    app.kubernetes.io/name: demdoe-postgres
  ports:
    - port: 5432
      targetPort: postgres
      name: postgres
