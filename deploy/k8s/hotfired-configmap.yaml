# hotfired's flags, read with --flagfile (one --name=value per line; docs/operations.md lists
# every flag). Inside the cluster hotfired speaks plaintext gRPC behind the TLS-terminating nginx
# of deploy/nginx/ (issue 6), so tokens are accepted from non-loopback peers; the NetworkPolicy
# in hotfired-networkpolicy.yaml lets only nginx and Prometheus reach the pods. Behind nginx's
# routing by run (docs/scaling.md) the bench's calls must carry x-hotfire-run-id
# (--require_routing_key); each pod's instance name is its host name, the StatefulSet's stable
# pod name (hotfired-0, ...), which deploy/nginx/upstreams.conf maps to its address.
# --data_dir is the pod's own volume claim (hotfired-statefulset.yaml): every accepted input is
# logged there before it is acknowledged, a restarted pod recovers its open sessions from it,
# and closed runs go to its run archive (docs/durability.md, docs/archive.md).
apiVersion: v1
kind: ConfigMap
metadata:
  name: hotfired-flags
  labels:
    app.kubernetes.io/name: hotfired
    app.kubernetes.io/part-of: hotfire
data:
  hotfired.flags: |
    --listen=0.0.0.0:50051
    --metrics_listen=0.0.0.0:9464
    --tenants=/etc/hotfire/tenants/tenants.json
    --allow_plaintext_tokens_from_any_peer
    --require_routing_key
    --max_sessions=300
    --replay_buffer_samples=10000
    --idle_timeout_s=1800
    --drain_timeout_s=1800
    --keepalive_s=20
    --keepalive_timeout_s=10
    --max_connection_age_grace_s=7200
    --data_dir=/var/lib/hotfire
    --fsync=batch
    --archive_max_age_s=31622400
    --archive_max_bytes=8589934592
