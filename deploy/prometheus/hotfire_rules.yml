# Alerting rules for hotfired (docs/metrics.md).
#
# These alerts serve operations, NOT the firing. A detector's fault flag reaches the bench through
# the gRPC stream within milliseconds of the deciding sample; an alert here comes after a scrape
# (every 5 s), a rule evaluation and a `for` wait: tens of seconds later. Never wire these to the
# test sequence or an abort.
#
# Every rule's runbook_url names its section of docs/operations.md ("Alert runbooks"), relative
# to the repository; a deployment that publishes the docs elsewhere rewrites the prefix
# (tests/deploy/test_prometheus_rules.py checks that every anchor exists).
groups:
  - name: hotfire
    rules:
      - alert: HotfireAlarmRaised
        expr: sum by (job, tenant, detector_kind) (increase(hotfire_alarms_raised_total[1m])) > 0
        labels:
          severity: info
        annotations:
          runbook_url: "docs/operations.md#hotfirealarmraised"
          summary: "{{ $labels.tenant }}: a {{ $labels.detector_kind }} detector raised an alarm"
          description: >-
            For the record and the post-test review only: the bench got the flag through its
            stream when it was decided, tens of seconds before this alert.

      - alert: HotfireDetectorDiverging
        expr: sum by (job, tenant, detector_kind) (hotfire_detectors_nis_out_of_bounds{bound="high"}) > 0
        for: 30s
        labels:
          severity: warning
        annotations:
          runbook_url: "docs/operations.md#hotfiredetectordiverging"
          summary: "{{ $labels.tenant }}: {{ $value }} Kalman filter(s) diverging"
          description: >-
            The EKF's windowed mean NIS is above its widened chi-square bound: the model (b,
            noise settings) does not fit the bench, and its residual's flags mean little. Check
            the run's configuration.

      - alert: HotfireStreamStalled
        expr: sum by (job, tenant) (hotfire_streams_stalled) > 0
        for: 30s
        labels:
          severity: warning
        annotations:
          runbook_url: "docs/operations.md#hotfirestreamstalled"
          summary: "{{ $labels.tenant }}: {{ $value }} bench stream(s) attached but silent"
          description: >-
            An attached stream has sent no batch for longer than hotfired's --metrics_stall_after_s:
            the acquisition or its network stopped, and the detectors are not watching.

      - alert: HotfireInputsRejected
        expr: sum by (job, tenant, reason) (rate(hotfire_samples_rejected_total[5m])) > 0
        for: 1m
        labels:
          severity: warning
        annotations:
          runbook_url: "docs/operations.md#hotfireinputsrejected"
          summary: "{{ $labels.tenant }}: samples rejected ({{ $labels.reason }})"
          description: >-
            Batches are being refused (BatchRejected); their samples never reach the detectors.

      - alert: HotfireRlsWindup
        expr: sum by (job, tenant) (hotfire_detectors_covariance_at_bound) > 0
        for: 5m
        labels:
          severity: info
        annotations:
          runbook_url: "docs/operations.md#hotfirerlswindup"
          summary: "{{ $labels.tenant }}: an RLS covariance sits at its bound"

      - alert: HotfireDown
        expr: up{job="hotfired"} == 0
        for: 1m
        labels:
          severity: critical
        annotations:
          runbook_url: "docs/operations.md#hotfiredown"
          summary: "hotfired {{ $labels.instance }} does not answer scrapes"
          description: >-
            The service (or its metrics endpoint) is down: no detector session is being served.

      - alert: HotfireAbsent
        expr: absent(up{job="hotfired"})
        for: 5m
        labels:
          severity: critical
        annotations:
          runbook_url: "docs/operations.md#hotfireabsent"
          summary: "no hotfired target is being scraped"

      - alert: HotfireRpcErrors
        expr: >-
          sum by (job, grpc_method, grpc_code) (rate(grpc_server_handled_total{
            grpc_service="hotfire.v1.SessionService", grpc_code=~"INTERNAL|UNKNOWN|DATA_LOSS"}[5m])) > 0
        for: 5m
        labels:
          severity: warning
        annotations:
          runbook_url: "docs/operations.md#hotfirerpcerrors"
          summary: "hotfired answers {{ $labels.grpc_method }} with {{ $labels.grpc_code }}"
          description: >-
            Calls end with a server-side error (not a client's mistake, not a lost session) for
            5 min: look for the request in hotfired's log.
