# Prometheus scrape configuration for deploy/compose.yaml: the same job and rules as
# prometheus.yml, with the target being the compose service `hotfired` and its metrics port
# (hotfired's --metrics_listen=0.0.0.0:9464 in compose.yaml). compose.yaml mounts this file as
# /etc/prometheus/prometheus.yml and hotfire_rules.yml beside it.
global:
  scrape_interval: 5s
  evaluation_interval: 5s

rule_files:
  - hotfire_rules.yml

scrape_configs:
  - job_name: hotfired
    static_configs:
      - targets: ['hotfired:9464']
        labels:
          bench: mascotte
