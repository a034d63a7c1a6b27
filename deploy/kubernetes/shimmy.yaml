# shimmy on Kubernetes: the HTTP service, a Dask scheduler and single-core Dask workers.
# Schema-validated and cross-checked by tests/system/test_deploy.py; never applied to a real
# cluster here (no Kubernetes API server is reachable from the development machines).
#
#   kubectl create namespace shimmy
#   kubectl -n shimmy create secret generic shimmy-db --from-literal=url=postgresql+psycopg://...
#   kubectl -n shimmy apply -f deploy/kubernetes/shimmy.yaml
#   kubectl -n shimmy scale deployment/shimmy-dask-worker --replicas=64   # one pod per core
#
# One image for every pod (IMAGE below: build it from the repo's Dockerfile with the "dask" extra
# installed, i.e. pip install ".[postgres,dask]", and push it to your registry). Workers must run
# the same revision as the service: a map refuses workers whose shimmy version or model equations
# differ. Kernels are compiled at first use inside each pod (the flags include -march=native), into
# an emptyDir cache; pods sharing a node may instead share a hostPath cache, the compile lock makes
# them compile once.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: shimmy-data
  labels: {app.kubernetes.io/name: shimmy}
spec:
  accessModes: [ReadWriteOnce]
  resources:
    requests: {storage: 5Gi}
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: shimmy-dask-scheduler
  labels: {app.kubernetes.io/name: shimmy, app.kubernetes.io/component: dask-scheduler}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: shimmy, app.kubernetes.io/component: dask-scheduler}
  template:
    metadata:
      labels: {app.kubernetes.io/name: shimmy, app.kubernetes.io/component: dask-scheduler}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001}
      containers:
        - name: scheduler
          image: registry.example.org/shimmy:0.1.0
          command: [dask, scheduler, --port, "8786"]
          ports:
            - {name: comm, containerPort: 8786}
          readinessProbe:
            tcpSocket: {port: comm}
            periodSeconds: 5
          resources:
            requests: {cpu: 500m, memory: 1Gi}
            limits: {memory: 2Gi}
---
apiVersion: v1
kind: Service
metadata:
  name: shimmy-dask-scheduler
  labels: {app.kubernetes.io/name: shimmy, app.kubernetes.io/component: dask-scheduler}
spec:
  selector: {app.kubernetes.io/name: shimmy, app.kubernetes.io/component: dask-scheduler}
  ports:
    - {name: comm, port: 8786, targetPort: comm}
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: shimmy-dask-worker
  labels: {app.kubernetes.io/name: shimmy, app.kubernetes.io/component: dask-worker}
spec:
  replicas: 4
  selector:
    matchLabels: {app.kubernetes.io/name: shimmy, app.kubernetes.io/component: dask-worker}
  template:
    metadata:
      labels: {app.kubernetes.io/name: shimmy, app.kubernetes.io/component: dask-worker}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001}
      containers:
        - name: worker
          image: registry.example.org/shimmy:0.1.0
          # the README's worker command, one single-threaded worker per pod (= per core)
          command:
            - dask
            - worker
            - tcp://shimmy-dask-scheduler:8786
            - --nworkers
            - "1"
            - --nthreads
            - "1"
            - --memory-limit
            - 1GiB
          env:
            - {name: SHIMMY_THREADS, value: "1"}
            - {name: SHIMMY_CACHE_DIR, value: /cache}
          volumeMounts:
            - {name: kernel-cache, mountPath: /cache}
          resources:
            requests: {cpu: "1", memory: 1Gi}
            limits: {cpu: "1", memory: 1536Mi}
      volumes:
        - name: kernel-cache
          emptyDir: {}
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: shimmy-service
  labels: {app.kubernetes.io/name: shimmy, app.kubernetes.io/component: service}
spec:
  replicas: 1
  strategy: {type: Recreate}  # one writer of the SQLite/PVC data directory
  selector:
    matchLabels: {app.kubernetes.io/name: shimmy, app.kubernetes.io/component: service}
  template:
    metadata:
      labels: {app.kubernetes.io/name: shimmy, app.kubernetes.io/component: service}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001, fsGroup: 10001}
      containers:
        - name: service
          image: registry.example.org/shimmy:0.1.0
          # a non-loopback bind needs users in the job store, else the container refuses to start
          # (and says so): run `shimmy users add NAME [--admin]` once, before, in a pod on the
          # same PVC or DATABASE_URL (e.g. a Job with this image and volume; it prints the key),
          # or set SHIMMY_ALLOW_UNAUTHENTICATED=1 for a trusted network
          command: [shimmy, serve, --host, 0.0.0.0, --port, "8000"]
          env:
            - {name: DASK_SCHEDULER_ADDRESS, value: "tcp://shimmy-dask-scheduler:8786"}
            - {name: SHIMMY_DATA_DIR, value: /data}
            - {name: SHIMMY_CACHE_DIR, value: /cache}
            - name: DATABASE_URL
              valueFrom:
                secretKeyRef: {name: shimmy-db, key: url, optional: true}
          ports:
            - {name: http, containerPort: 8000}
          readinessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 10
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            initialDelaySeconds: 20
            periodSeconds: 30
          volumeMounts:
            - {name: data, mountPath: /data}
            - {name: kernel-cache, mountPath: /cache}
          resources:
            requests: {cpu: "2", memory: 2Gi}
            limits: {memory: 4Gi}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: shimmy-data}
        - name: kernel-cache
          emptyDir: {}
---
apiVersion: v1
kind: Service
metadata:
  name: shimmy
  labels: {app.kubernetes.io/name: shimmy, app.kubernetes.io/component: service}
spec:
  selector: {app.kubernetes.io/name: shimmy, app.kubernetes.io/component: service}
  ports:
    - {name: http, port: 80, targetPort: http}
