# Prometheus scrape configuration for hotfired (docs/metrics.md).
# hotfired serves /metrics on --metrics_listen (127.0.0.1:9464 by default: run Prometheus on the
# same host, or give hotfired a routable address on a private network).
global:
  scrape_interval: 5s
  evaluation_interval: 5s

rule_files:
  - hotfire_rules.yml

scrape_configs:
  - job_name: hotfired
    static_configs:
      - targets: ['127.0.0.1:9464']
        labels:
          bench: mascotte
