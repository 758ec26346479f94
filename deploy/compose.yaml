# Hotfire on one host (Compose specification; docs/compose.md): hotfired, its web dashboard,
# Prometheus with Hotfire's alert rules, and Grafana with Hotfire's dashboard provisioned.
#
#   docker compose -f deploy/compose.yaml up -d          # or: podman-compose -f deploy/compose.yaml up -d
#
# Every port is published on 127.0.0.1 only. On the compose network hotfired is not reached from
# loopback (the dashboard is another container, and Docker's published ports arrive from the
# bridge's gateway), so it accepts tokens over plaintext from any peer: safe on this host-private
# network, never on a routable one. To serve benches on other machines, use TLS
# (deploy/compose/compose.tls.yaml) and publish on the bench network's address there.
#
# Variables (an .env file beside this one, or the environment):
#   HOTFIRE_TENANTS_FILE  the tenants file (default: the example, whose tokens are published)
#   HOTFIRE_IMAGE         the Hotfire image (default: localhost/hotfire:0.1.0, deploy/Dockerfile)
name: hotfire

x-logging: &logging
  # hotfired logs one JSON line per event (docs/operations.md); bound what stays on disk.
  driver: json-file
  options:
    max-size: 50m
    max-file: "5"

services:
  hotfired:
    image: ${HOTFIRE_IMAGE:-localhost/hotfire:0.1.0}
    # The image's ENTRYPOINT is hotfired; these are its flags (docs/operations.md).
    command:
      - --listen=0.0.0.0:50051
      - --metrics_listen=0.0.0.0:9464
      - --tenants=/etc/hotfire/tenants/tenants.json
      # The compose network is not loopback (see the top of this file).
      - --allow_plaintext_tokens_from_any_peer
      # Memory: 300 full sessions x 2.4 MiB + ~100 MiB fit mem_limit (docs/service-performance.md).
      - --max_sessions=300
      - --replay_buffer_samples=10000
      - --idle_timeout_s=1800
      # On SIGTERM (docker compose stop/down) open runs may go on for 30 min: a firing finishes.
      - --drain_timeout_s=1800
      # Durable sessions and the run archive on the named volume below (docs/durability.md,
      # docs/archive.md): a restarted hotfired recovers its open runs.
      - --data_dir=/var/lib/hotfire
      - --fsync=batch
      - --log_level=info
    # Longer than --drain_timeout_s plus gRPC's 5 s stop, or the engine kills a draining hotfired
    # (SIGKILL) and the runs it is finishing are lost. A second SIGTERM ends the drain at once:
    #   docker compose kill -s TERM hotfired
    stop_grace_period: 32m
    stop_signal: SIGTERM
    user: "10001:10001"
    read_only: true
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    mem_limit: 1g
    restart: unless-stopped
    # Liveness: a draining hotfired is NOT_SERVING for readiness but alive, and must not be
    # reported unhealthy. Docker reserves a health command's exit code 2 (the probe's
    # "unreachable"): map every failure to 1.
    healthcheck:
      test: ["CMD-SHELL", "hotfire-health-probe --addr 127.0.0.1:50051 --service hotfire.liveness || exit 1"]
      interval: 10s
      timeout: 5s
      retries: 3
      start_period: 10s
    volumes:
      # A single file: replace its content in place (cp, not mv: a bind mount keeps the old
      # inode), then `docker compose kill -s HUP hotfired` reloads it (docs/compose.md).
      - type: bind
        source: ${HOTFIRE_TENANTS_FILE:-./tenants.example.json}
        target: /etc/hotfire/tenants/tenants.json
        read_only: true
      # --data_dir: the image makes /var/lib/hotfire uid 10001's, and a new named volume takes
      # that ownership.
      - type: volume
        source: hotfired-data
        target: /var/lib/hotfire
    ports:
      - "127.0.0.1:50051:50051"
    networks: [hotfire]
    logging: *logging

  dashboard:
    image: ${HOTFIRE_IMAGE:-localhost/hotfire:0.1.0}
    entrypoint: ["/usr/bin/hotfire-dashboard"]
    command:
      # Plain HTTP, published on loopback only; HTTPS for other machines is nginx's in front
      # (deploy/nginx/dashboard.conf, docs/dashboard.md#https). Published ports reach the
      # container from the runtime's proxy address, so this host's browsers share the
      # per-address limits (--max_connections_per_address 16, --max_sse_per_address 8).
      - --listen=0.0.0.0:8080
      - --hotfired=hotfired:50051
      - --web_root=/usr/share/hotfire/dashboard
    user: "10001:10001"
    read_only: true
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    restart: unless-stopped
    stop_grace_period: 10s
    depends_on:
      hotfired:
        condition: service_healthy
    ports:
      - "127.0.0.1:8080:8080"
    networks: [hotfire]
    logging: *logging

  prometheus:
    image: localhost/hotfire-prometheus:2.42.0
    # Built from Debian 12's prometheus package (no registry needed).
    build:
      context: ./prometheus
      dockerfile: Containerfile
      args:
        PROMETHEUS_VERSION: 2.42.0+ds-5+deb12u1
    read_only: true
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    restart: unless-stopped
    volumes:
      # The compose scrape file targets hotfired:9464; edit it and `docker compose kill -s HUP
      # prometheus` to reload.
      - type: bind
        source: ./prometheus/prometheus.compose.yml
        target: /etc/prometheus/prometheus.yml
        read_only: true
      - type: bind
        source: ./prometheus/hotfire_rules.yml
        target: /etc/prometheus/hotfire_rules.yml
        read_only: true
      - type: volume
        source: prometheus-data
        target: /var/lib/prometheus/metrics2
    ports:
      - "127.0.0.1:9090:9090"
    networks: [hotfire]
    logging: *logging

  grafana:
    # Not packaged in Debian 12: the upstream image, pinned. It could not be pulled or run where
    # this file was written (no registry reachable): docs/compose.md says what was checked.
    image: docker.io/grafana/grafana-oss:10.4.2
    restart: unless-stopped
    environment:
      # No calls home from a test site.
      GF_ANALYTICS_REPORTING_ENABLED: "false"
      GF_ANALYTICS_CHECK_FOR_UPDATES: "false"
      GF_ANALYTICS_CHECK_FOR_PLUGIN_UPDATES: "false"
      GF_NEWS_NEWS_FEED_ENABLED: "false"
      GF_DASHBOARDS_DEFAULT_HOME_DASHBOARD_PATH: /etc/grafana/dashboards/hotfire/hotfire-dashboard.json
    volumes:
      # The datasource (uid `prometheus`) and the dashboard provider.
      - type: bind
        source: ./grafana/provisioning
        target: /etc/grafana/provisioning
        read_only: true
      # The provisioning variant of the dashboard (make-provisioned.py), not the import JSON.
      - type: bind
        source: ./grafana/hotfire-dashboard.provisioned.json
        target: /etc/grafana/dashboards/hotfire/hotfire-dashboard.json
        read_only: true
      - type: volume
        source: grafana-data
        target: /var/lib/grafana
    depends_on:
      - prometheus
    ports:
      - "127.0.0.1:3000:3000"
    networks: [hotfire]
    logging: *logging

networks:
  hotfire:
    driver: bridge

volumes:
  hotfired-data:
  prometheus-data:
  grafana-data:
