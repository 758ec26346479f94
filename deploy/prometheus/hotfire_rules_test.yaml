# promtool test rules deploy/prometheus/hotfire_rules_test.yaml (run by ctest: metrics.promtool).
rule_files:
  - hotfire_rules.yml

evaluation_interval: 5s

tests:
  # One alarm raised at minute 2: HotfireAlarmRaised while it is within the last minute.
  - interval: 15s
    input_series:
      - series: 'hotfire_alarms_raised_total{job="hotfired",tenant="mascotte",detector_kind="ekf"}'
        values: '0x8 1x8'
      - series: 'up{job="hotfired",instance="127.0.0.1:9464"}'
        values: '1x16'
    alert_rule_test:
      - eval_time: 1m
        alertname: HotfireAlarmRaised
        exp_alerts: []
      - eval_time: 2m30s
        alertname: HotfireAlarmRaised
        exp_alerts:
          - exp_labels: {severity: info, job: hotfired, tenant: mascotte, detector_kind: ekf}
            exp_annotations:
              runbook_url: "docs/operations.md#hotfirealarmraised"
              summary: "mascotte: a ekf detector raised an alarm"
              description: >-
                For the record and the post-test review only: the bench got the flag through its
                stream when it was decided, tens of seconds before this alert.
      - eval_time: 4m
        alertname: HotfireAlarmRaised
        exp_alerts: []

  # A diverging filter for 45 s fires after its 30 s wait; a short blip does not.
  - interval: 5s
    input_series:
      - series: 'hotfire_detectors_nis_out_of_bounds{job="hotfired",tenant="mascotte",detector_kind="ekf",bound="high"}'
        values: '0 0 1 0 0 0 1x9'
      - series: 'hotfire_detectors_nis_out_of_bounds{job="hotfired",tenant="mascotte",detector_kind="ekf",bound="low"}'
        values: '1x15'
    alert_rule_test:
      - eval_time: 20s
        alertname: HotfireDetectorDiverging
        exp_alerts: []
      - eval_time: 70s
        alertname: HotfireDetectorDiverging
        exp_alerts:
          - exp_labels: {severity: warning, job: hotfired, tenant: mascotte, detector_kind: ekf}
            exp_annotations:
              runbook_url: "docs/operations.md#hotfiredetectordiverging"
              summary: "mascotte: 1 Kalman filter(s) diverging"
              description: >-
                The EKF's windowed mean NIS is above its widened chi-square bound: the model (b,
                noise settings) does not fit the bench, and its residual's flags mean little. Check
                the run's configuration.

  # A stalled stream, inputs rejected and the service down.
  - interval: 15s
    input_series:
      - series: 'hotfire_streams_stalled{job="hotfired",tenant="demo"}'
        values: '0 0 1 1 1 1 1 1'
      - series: 'hotfire_samples_rejected_total{job="hotfired",tenant="demo",reason="ragged"}'
        values: '0 0 100 200 300 400 500 600 700 800'
      - series: 'up{job="hotfired",instance="127.0.0.1:9464"}'
        values: '1 1 1 0 0 0 0 0 0 0'
    alert_rule_test:
      - eval_time: 1m
        alertname: HotfireStreamStalled
        exp_alerts:
          - exp_labels: {severity: warning, job: hotfired, tenant: demo}
            exp_annotations:
              runbook_url: "docs/operations.md#hotfirestreamstalled"
              summary: "demo: 1 bench stream(s) attached but silent"
              description: >-
                An attached stream has sent no batch for longer than hotfired's --metrics_stall_after_s:
                the acquisition or its network stopped, and the detectors are not watching.
      - eval_time: 2m
        alertname: HotfireInputsRejected
        exp_alerts:
          - exp_labels: {severity: warning, job: hotfired, tenant: demo, reason: ragged}
            exp_annotations:
              runbook_url: "docs/operations.md#hotfireinputsrejected"
              summary: "demo: samples rejected (ragged)"
              description: >-
                Batches are being refused (BatchRejected); their samples never reach the detectors.
      - eval_time: 1m
        alertname: HotfireDown
        exp_alerts: []
      - eval_time: 2m
        alertname: HotfireDown
        exp_alerts:
          - exp_labels: {severity: critical, job: hotfired, instance: "127.0.0.1:9464"}
            exp_annotations:
              runbook_url: "docs/operations.md#hotfiredown"
              summary: "hotfired 127.0.0.1:9464 does not answer scrapes"
              description: >-
                The service (or its metrics endpoint) is down: no detector session is being served.

  # Server-side errors of the service for 5 min fire HotfireRpcErrors; a client's mistakes
  # (INVALID_ARGUMENT) and a lost session (ABORTED) do not.
  - interval: 30s
    input_series:
      - series: >-
          grpc_server_handled_total{job="hotfired",grpc_service="hotfire.v1.SessionService",
          grpc_method="CreateSession",grpc_type="unary",grpc_code="INTERNAL"}
        values: '0+1x30'
      - series: >-
          grpc_server_handled_total{job="hotfired",grpc_service="hotfire.v1.SessionService",
          grpc_method="GetSession",grpc_type="unary",grpc_code="INVALID_ARGUMENT"}
        values: '0+5x30'
      - series: >-
          grpc_server_handled_total{job="hotfired",grpc_service="hotfire.v1.SessionService",
          grpc_method="StreamSamples",grpc_type="bidi_stream",grpc_code="ABORTED"}
        values: '0+5x30'
    alert_rule_test:
      - eval_time: 3m
        alertname: HotfireRpcErrors
        exp_alerts: []
      - eval_time: 12m
        alertname: HotfireRpcErrors
        exp_alerts:
          - exp_labels: {severity: warning, job: hotfired, grpc_method: CreateSession, grpc_code: INTERNAL}
            exp_annotations:
              runbook_url: "docs/operations.md#hotfirerpcerrors"
              summary: "hotfired answers CreateSession with INTERNAL"
              description: >-
                Calls end with a server-side error (not a client's mistake, not a lost session) for
                5 min: look for the request in hotfired's log.
