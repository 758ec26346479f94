# Grafana datasource provisioning (deploy/compose.yaml mounts deploy/grafana/provisioning/ at
# /etc/grafana/provisioning). The uid is fixed: the provisioned dashboard
# (hotfire-dashboard.provisioned.json, made by make-provisioned.py) names it in every panel.
apiVersion: 1
datasources:
  - name: Prometheus
    uid: prometheus
    type: prometheus
    access: proxy
    # The compose service `prometheus`, on the compose network.
    url: http://prometheus:9090
    isDefault: true
    editable: false
    jsonData:
      # Prometheus scrapes hotfired every 5 s (deploy/prometheus/prometheus.compose.yml).
      timeInterval: 5s
