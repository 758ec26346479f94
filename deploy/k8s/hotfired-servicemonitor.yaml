# Prometheus Operator: scrape every hotfired pod's /metrics (docs/metrics.md). Without the
# operator, deploy/prometheus/prometheus.yml is the equivalent static configuration.
apiVersion: monitoring.coreos.com/v1
kind: ServiceMonitor
metadata:
  name: hotfired
  labels:
    app.kubernetes.io/name: hotfired
    app.kubernetes.io/part-of: hotfire
spec:
  selector:
    matchLabels:
      app.kubernetes.io/name: hotfired
  endpoints:
    - port: metrics
      path: /metrics
      interval: 15s
      scrapeTimeout: 10s
