# hotfired as a StatefulSet: sessions live in one instance, so each pod needs a stable name
# (hotfired-0, hotfired-1, ...) that the session-routing nginx lists as an upstream (Debian's
# nginx 1.22 resolves upstream names only when it starts or reloads), and a volume of its own
# (the claim template `data`, --data_dir=/var/lib/hotfire): when a pod restarts, on this node or
# another, it gets its claim back and recovers its open sessions with their ids, sequence
# numbers, alarms and acknowledgements; benches resume as after a broken stream
# (docs/durability.md). The claim also holds the run archive (docs/archive.md), 10 GiB at most
# by --archive_max_bytes (the ConfigMap: 8 GiB), so 20 GiB leaves room for the open runs' logs.
#
# Sizing, from docs/service-performance.md (2-core machine, load generator beside the server):
# one core holds about 150 sessions at 1 kHz with a p99 round trip under 3 ms; a full session
# takes 2.4 MiB (replay buffer of 10 000 samples). --max_sessions=300 (the ConfigMap) bounds
# memory at about 300 x 2.4 MiB + 100 MiB. No CPU limit: throttling a firing's server adds
# latency to every alarm; the request reserves what the figures need.
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: hotfired
  labels:
    app.kubernetes.io/name: hotfired
    app.kubernetes.io/part-of: hotfire
spec:
  serviceName: hotfired
  replicas: 3
  podManagementPolicy: Parallel
  selector:
    matchLabels:
      app.kubernetes.io/name: hotfired
  template:
    metadata:
      labels:
        app.kubernetes.io/name: hotfired
        app.kubernetes.io/part-of: hotfire
    spec:
      # SIGTERM starts a drain: not ready (no new sessions), open runs go on until they close or
      # --drain_timeout_s (30 min) passes. The grace period covers that drain and a margin, so a
      # node drain never cuts a firing short.
      terminationGracePeriodSeconds: 1920
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: hotfired
          image: hotfire:0.1.0
          imagePullPolicy: IfNotPresent
          command: ["/usr/bin/hotfired"]
          args: ["--flagfile=/etc/hotfire/flags/hotfired.flags"]
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
            - name: metrics
              containerPort: 9464
              protocol: TCP
          # Native gRPC probes (grpc.health.v1) on different service names: a draining
          # instance reports NOT_SERVING for readiness but stays alive, so it is taken out of
          # rotation and not killed.
          startupProbe:
            grpc:
              port: 50051
              service: hotfire.liveness
            periodSeconds: 2
            failureThreshold: 30
          livenessProbe:
            grpc:
              port: 50051
              service: hotfire.liveness
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          readinessProbe:
            grpc:
              port: 50051
              service: hotfire.v1.SessionService
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 2
          resources:
            requests:
              cpu: "1"
              memory: 800Mi
            limits:
              memory: 1Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: flags
              mountPath: /etc/hotfire/flags
              readOnly: true
            - name: tenants
              mountPath: /etc/hotfire/tenants
              readOnly: true
            # --data_dir: writable (the root filesystem is not); fsGroup 10001 owns it.
            - name: data
              mountPath: /var/lib/hotfire
      volumes:
        - name: flags
          configMap:
            name: hotfired-flags
        # The tenants file holds token hashes only (docs/tenants.md); after editing the
        # Secret, `kill -HUP` (or a rollout) makes hotfired re-read it.
        - name: tenants
          secret:
            secretName: hotfire-tenants
  # One claim per pod, kept when the pod goes (and when the StatefulSet is scaled down: delete
  # a claim by hand only once its runs are exported or backed up, docs/archive.md).
  volumeClaimTemplates:
    - metadata:
        name: data
        labels:
          app.kubernetes.io/name: hotfired
          app.kubernetes.io/part-of: hotfire
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 20Gi
