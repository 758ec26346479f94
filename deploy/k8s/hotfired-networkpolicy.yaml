# hotfired accepts tokens over plaintext inside the cluster (the ConfigMap's
# --allow_plaintext_tokens_from_any_peer), so only the session-routing nginx may reach its gRPC
# port, and only Prometheus its metrics port. The kubelet's gRPC probes are not subject to it.
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: hotfired
  labels:
    app.kubernetes.io/name: hotfired
    app.kubernetes.io/part-of: hotfire
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: hotfired
  policyTypes: ["Ingress"]
  ingress:
    - from:
        - podSelector:
            matchLabels:
              app.kubernetes.io/name: hotfire-nginx
      ports:
        - port: 50051
          protocol: TCP
    - from:
        - namespaceSelector: {}
          podSelector:
            matchLabels:
              app.kubernetes.io/name: prometheus
      ports:
        - port: 9464
          protocol: TCP
