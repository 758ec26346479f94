// hotfired: the Hotfire service. Multi-tenant detector sessions behind streaming gRPC
// (hotfire.v1.SessionService), with grpc.health.v1 health checking and server reflection.
//
// Signals: SIGHUP reloads the tenants file (a bad file is refused and the old tenants stay);
// TLS certificates are re-read by a file watcher every --tls_refresh_s seconds. SIGTERM (or
// SIGINT) drains: health goes NOT_SERVING, no new sessions, every stream is told, open streams
// are kept until their runs close or --drain_timeout_s passes; then what was still open is logged
// as lost and the process exits. A second SIGTERM skips the wait.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/status/statusor.h"
#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/synchronization/mutex.h"
#include "absl/synchronization/notification.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "absl/cleanup/cleanup.h"
#include "grpc/support/log.h"
#include "grpcpp/ext/proto_server_reflection_plugin.h"
#include "grpcpp/grpcpp.h"
#include "grpcpp/health_check_service_interface.h"
#include "grpcpp/security/server_credentials.h"
#include "grpcpp/security/tls_certificate_provider.h"
#include "grpcpp/security/tls_credentials_options.h"
#include "hotfire/cmdline/daemon_flags.h"
#include "hotfire/cmdline/seconds_flag.h"
#include "hotfire/metrics/build_info.h"
#include "hotfire/metrics/grpc_metrics_interceptor.h"
#include "hotfire/metrics/journal_collector.h"
#include "hotfire/metrics/process_collector.h"
#include "hotfire/metrics/service_metrics.h"
#include "hotfire/metrics/stream_activity_collector.h"
#include "hotfire/journal/log_file.h"
#include "hotfire/archive/run_archive.h"
#include "hotfire/server/file_session_store.h"
#include "hotfire/server/clock.h"
#include "hotfire/server/housekeeper.h"
#include "hotfire/server/session_lifecycle.h"
#include "hotfire/server/session_recovery.h"
#include "hotfire/server/session_registry.h"
#include "hotfire/server/tenants.h"
#include "prometheus/counter.h"
#include "prometheus/exposer.h"
#include "hotfire/service/hotfire_service.h"
#include "hotfire/service/structured_log.h"

ABSL_FLAG(std::string, listen, "127.0.0.1:50051", "address:port to serve gRPC on (port 0: any free port)");
ABSL_FLAG(std::string, port_file, "", "if set, the chosen port is written to this file once listening");
ABSL_FLAG(std::string, tenants, "", "tenants file (JSON, see docs/tenants.md); required");
ABSL_FLAG(std::string, check_tenants, "",
          "validate this tenants file as a start would (JSON, token hashes, quotas, with the --max_* flags given), "
          "print 'FILE: OK' and exit 0, or the first error and exit 1; starts no server, touches no --data_dir");
ABSL_FLAG(std::string, tls_cert, "", "PEM certificate chain; with --tls_key, serve TLS only");
ABSL_FLAG(std::string, tls_key, "", "PEM private key of --tls_cert");
ABSL_FLAG(std::string, tls_client_ca, "", "PEM CA bundle: require and verify client certificates");
ABSL_FLAG(int32_t, tls_refresh_s, 10, "how often the TLS files are re-read, seconds");
ABSL_FLAG(bool, allow_plaintext_tokens_from_any_peer, false,
          "accept tokens over plaintext from non-loopback peers (only behind a TLS-terminating proxy on a "
          "private network)");
ABSL_FLAG(std::string, instance_name, "",
          "this instance's name, reported in every session and sent back by clients as x-hotfire-instance "
          "(docs/scaling.md); [A-Za-z0-9_.-], at most 63 characters; empty: the host name");
ABSL_FLAG(bool, require_routing_key, false,
          "refuse CreateSession and StreamSamples without x-hotfire-run-id metadata (behind a proxy routing by "
          "run, docs/scaling.md)");
ABSL_FLAG(int64_t, max_message_bytes, 4 << 20, "largest request message accepted, bytes");
ABSL_FLAG(int32_t, max_batch_samples, 10'000, "samples in one batch");
ABSL_FLAG(int32_t, max_channels, 64, "channels in one run");
ABSL_FLAG(int32_t, max_detectors, 32, "detectors in one run (a tenant's quota may lower it)");
ABSL_FLAG(int64_t, max_theta_samples, 200'000, "any detector window, samples (bounds memory per detector)");
ABSL_FLAG(int64_t, replay_buffer_samples, 10'000,
          "per session: samples of outputs kept for resume and watch (about 180 bytes each with 2 detectors)");
ABSL_FLAG(int64_t, max_events_per_session, 100'000, "alarm events kept per session");
ABSL_FLAG(int32_t, max_watchers_per_session, 8, "watchers of one session");
ABSL_FLAG(int32_t, max_watchers, 1'000, "watchers over all sessions");
ABSL_FLAG(int32_t, max_sessions, 10'000, "open sessions over all tenants");
ABSL_FLAG(int32_t, max_tenant_open_sessions, 100,
          "open sessions of one tenant: the default of a tenant's max_open_sessions quota, and its cap");
ABSL_FLAG(double, max_tenant_samples_per_second, 2'000'000,
          "cap on a tenant's samples per second (its quota, summed over its open sessions)");
ABSL_FLAG(int32_t, max_page_size, 500, "largest ListSessions page");
ABSL_FLAG(int32_t, max_stream_queue, 64, "responses queued to a bench stream before the server stops reading it");
ABSL_FLAG(double, idle_timeout_s, 30 * 60, "an open session with no activity this many seconds is closed");
ABSL_FLAG(double, closed_retention_s, 24 * 3600, "how long closed sessions' summaries are kept, seconds");
ABSL_FLAG(double, keepalive_s, 20, "the server pings an idle connection every this many seconds");
ABSL_FLAG(double, keepalive_timeout_s, 10, "a ping unanswered this many seconds closes the connection");
ABSL_FLAG(double, min_ping_interval_s, 5, "clients may ping at most every this many seconds");
ABSL_FLAG(double, max_connection_age_s, std::numeric_limits<double>::infinity(),
          "connections are asked to reconnect after this many seconds (inf: never)");
ABSL_FLAG(double, max_connection_age_grace_s, 2 * 3600,
          "after max_connection_age_s, open streams get this many seconds to end (longer than a firing)");
ABSL_FLAG(double, drain_timeout_s, 15 * 60, "on SIGTERM, how many seconds open runs may go on");
ABSL_FLAG(std::string, data_dir, "",
          "durable sessions: every session's inputs are logged here before they are acknowledged, and the "
          "open sessions are recovered from it at start (docs/durability.md); empty: sessions live in memory only");
ABSL_FLAG(std::string, fsync, "batch",
          "when the session logs reach the disk: batch (before every acknowledgement), interval:N ms, or none");
ABSL_FLAG(double, archive_max_age_s, 366 * 24 * 3600,
          "with --data_dir: closed runs are kept in the run archive this many seconds after their close "
          "(docs/archive.md; 31622400: 366 days)");
ABSL_FLAG(int64_t, archive_max_bytes, int64_t{10} << 30,
          "with --data_dir: the run archive's size bound in bytes; past it the oldest runs are deleted");
ABSL_FLAG(std::string, log_level, "info", "debug, info, warning or error");
ABSL_FLAG(std::string, metrics_listen, "127.0.0.1:9464",
          "address:port of the Prometheus /metrics endpoint (port 0: any free port; empty: no metrics)");
ABSL_FLAG(std::string, metrics_port_file, "", "if set, the metrics port is written to this file once listening");
ABSL_FLAG(double, metrics_stall_after_s, 10,
          "an attached stream that sent nothing this many seconds counts as stalled (hotfire_streams_stalled)");
ABSL_FLAG(double, metrics_rate_tolerance, 0.05,
          "relative difference of observed and declared sample rate counted as off rate (hotfire_sessions_off_rate)");
ABSL_FLAG(int64_t, metrics_nis_window, 1000, "samples of the EKF NIS window mean (docs/metrics.md)");
ABSL_FLAG(double, metrics_nis_tolerance, 10,
          "factor widening the NIS window mean's 99.9 % chi-square bounds for model error (>= 1)");

namespace {

using hotfire::service::StructuredLog;

std::string Version() { return HOTFIRE_VERSION; }

int ToMs(absl::Duration d) {
  if (d == absl::InfiniteDuration()) return INT32_MAX;
  return static_cast<int>(std::min<int64_t>(absl::ToInt64Milliseconds(d), INT32_MAX));
}

// gRPC's own messages (a failed TLS handshake, a misbehaving client) as JSON lines like every
// other, so that stderr stays one JSON object per line. The log is never destroyed: gRPC's
// threads may still write while main returns.
std::atomic<StructuredLog*> grpc_log{nullptr};

void LogFromGrpc(gpr_log_func_args* args) {
  StructuredLog* log = grpc_log.load();
  if (log == nullptr) return;
  const StructuredLog::Level level = args->severity == GPR_LOG_SEVERITY_ERROR  ? StructuredLog::Level::kWarning
                                     : args->severity == GPR_LOG_SEVERITY_INFO ? StructuredLog::Level::kInfo
                                                                               : StructuredLog::Level::kDebug;
  log->Write(level, "grpc", {{"file", args->file}, {"line", args->line}, {"message", args->message}});
}

StructuredLog::Level ParseLevel(const std::string& s) {
  if (s == "debug") return StructuredLog::Level::kDebug;
  if (s == "warning") return StructuredLog::Level::kWarning;
  if (s == "error") return StructuredLog::Level::kError;
  return StructuredLog::Level::kInfo;
}

// --instance_name, or the host name when empty (a StatefulSet pod's host name is its stable name).
absl::StatusOr<std::string> InstanceName(const std::string& flag) {
  std::string name = flag;
  if (name.empty()) {
    char host[256] = {};
    if (gethostname(host, sizeof(host) - 1) != 0) return absl::InternalError("gethostname failed; set --instance_name");
    name = host;
  }
  if (name.empty() || name.size() > 63) {
    return absl::InvalidArgumentError(absl::StrCat("'", name.substr(0, 80), "' must have 1 to 63 characters"));
  }
  for (char c : name) {
    if (!absl::ascii_isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_' && c != '.') {
      return absl::InvalidArgumentError(absl::StrCat("'", name, "' has a character outside [A-Za-z0-9_.-]"));
    }
  }
  return name;
}

// Every duration flag is a double number of seconds ("_s"), checked once here.
struct Durations {
  absl::Duration idle_timeout, closed_retention, keepalive, keepalive_timeout, min_ping_interval, max_connection_age,
      max_connection_age_grace, drain_timeout, archive_max_age, metrics_stall_after;
};

absl::StatusOr<Durations> DurationFlags() {
  using hotfire::cmdline::Infinity;
  Durations d;
  const struct {
    const char* name;
    double seconds;
    double min_seconds;
    Infinity infinity;
    absl::Duration* out;
  } flags[] = {
      {"idle_timeout_s", absl::GetFlag(FLAGS_idle_timeout_s), 0, Infinity::kAllowed, &d.idle_timeout},
      {"closed_retention_s", absl::GetFlag(FLAGS_closed_retention_s), 0, Infinity::kAllowed, &d.closed_retention},
      {"keepalive_s", absl::GetFlag(FLAGS_keepalive_s), 0.001, Infinity::kRefused, &d.keepalive},
      {"keepalive_timeout_s", absl::GetFlag(FLAGS_keepalive_timeout_s), 0.001, Infinity::kRefused,
       &d.keepalive_timeout},
      {"min_ping_interval_s", absl::GetFlag(FLAGS_min_ping_interval_s), 0, Infinity::kRefused, &d.min_ping_interval},
      {"max_connection_age_s", absl::GetFlag(FLAGS_max_connection_age_s), 0.001, Infinity::kAllowed,
       &d.max_connection_age},
      {"max_connection_age_grace_s", absl::GetFlag(FLAGS_max_connection_age_grace_s), 0, Infinity::kAllowed,
       &d.max_connection_age_grace},
      {"drain_timeout_s", absl::GetFlag(FLAGS_drain_timeout_s), 0, Infinity::kAllowed, &d.drain_timeout},
      {"archive_max_age_s", absl::GetFlag(FLAGS_archive_max_age_s), 0, Infinity::kRefused, &d.archive_max_age},
      {"metrics_stall_after_s", absl::GetFlag(FLAGS_metrics_stall_after_s), 0.001, Infinity::kRefused,
       &d.metrics_stall_after},
  };
  for (const auto& f : flags) {
    absl::StatusOr<absl::Duration> duration = hotfire::cmdline::SecondsFlag(f.name, f.seconds, f.min_seconds, f.infinity);
    if (!duration.ok()) return duration.status();
    *f.out = *duration;
  }
  return d;
}

// The server's quota caps and defaults, from the flags (the tenants file is checked against them).
hotfire::server::QuotaDefaults QuotaDefaultsFromFlags() {
  hotfire::server::QuotaDefaults quota_defaults;
  quota_defaults.max_detectors_per_session = absl::GetFlag(FLAGS_max_detectors);
  quota_defaults.max_open_sessions =
      std::min(absl::GetFlag(FLAGS_max_tenant_open_sessions), absl::GetFlag(FLAGS_max_sessions));
  quota_defaults.max_samples_per_second = absl::GetFlag(FLAGS_max_tenant_samples_per_second);
  return quota_defaults;
}

// --check_tenants FILE: what a start would say of the file, and nothing else.
int CheckTenants(const std::string& path) {
  hotfire::server::TenantRegistry tenants(QuotaDefaultsFromFlags());
  if (absl::Status s = tenants.Load(path); !s.ok()) {
    std::fprintf(stderr, "hotfired: %s\n", std::string(s.message()).c_str());
    return 1;
  }
  std::printf("%s: OK\n", path.c_str());
  return 0;
}

void LogHousekeeping(StructuredLog& log, const hotfire::server::Housekeeper::Pass& pass,
                     const hotfire::archive::RunArchive* archive) {
  for (const auto& session : pass.expired) {
    const hotfire::v1::Session s = session->Snapshot();
    log.Info("session_expired", {{"tenant", s.tenant()},
                                 {"session", s.session_id()},
                                 {"run_id", s.run_id()},
                                 {"samples_processed", s.counts().samples_processed()},
                                 {"alarms_raised", s.counts().alarms_raised()}});
  }
  for (const auto& session : pass.archived) {
    log.Info("run_archived", {{"tenant", session->tenant()}, {"session", session->session_id()},
                              {"run_id", session->run_id()}});
  }
  for (const auto& [session_id, status] : pass.archive_failures) {
    log.Error("run_archive_refused", {{"session", session_id},
                                      {"reason", std::string(status.message())},
                                      {"archive", archive->path()},
                                      {"kept", "in memory and in its log; tried again every second"}});
  }
  if (pass.retention_ran) {
    if (!pass.retention_deleted.ok()) {
      log.Error("archive_retention_failed", {{"archive", archive->path()},
                                             {"reason", std::string(pass.retention_deleted.status().message())}});
    } else if (*pass.retention_deleted > 0) {
      log.Info("archive_retention", {{"archive", archive->path()},
                                     {"runs_deleted", *pass.retention_deleted},
                                     {"runs_kept", archive->run_count()}});
    }
  }
}

// The end of a drain: each session still open then, kept in its log for the next start or lost.
void LogDrain(StructuredLog& log, const hotfire::server::DrainReport& report,
              const hotfire::server::FileSessionStore* store) {
  for (const hotfire::server::DrainReport::Unfinished& u : report.unfinished) {
    if (report.kept) {
      log.Info("session_kept_for_restart", {{"tenant", u.tenant},
                                            {"session", u.session_id},
                                            {"run_id", u.run_id},
                                            {"samples_processed", u.samples_processed},
                                            {"data_dir", store->data_dir()}});
    } else {
      log.Warning("session_lost_on_shutdown", {{"tenant", u.tenant},
                                               {"session", u.session_id},
                                               {"run_id", u.run_id},
                                               {"samples_processed", u.samples_processed},
                                               {"alarms_raised", u.alarms_raised},
                                               {"attached", u.attached}});
    }
  }
}

void LogRecovery(StructuredLog& log, const hotfire::server::FileSessionStore& store,
                 const hotfire::server::RecoveryReport& report) {
  int64_t recovered = 0;
  for (const hotfire::server::RecoveredSession& r : report.sessions) {
    if (!r.tail_problem.empty()) {
      log.Warning("session_log_tail_cut", {{"session", r.session_id},
                                           {"cut_bytes", r.cut_bytes},
                                           {"problem", r.tail_problem}});
    }
    if (!r.status.ok()) {
      log.Error("session_not_recovered", {{"tenant", r.tenant},
                                          {"session", r.session_id},
                                          {"run_id", r.run_id},
                                          {"reason", std::string(r.status.message())}});
      continue;
    }
    ++recovered;
    log.Info("session_recovered", {{"tenant", r.tenant},
                                   {"session", r.session_id},
                                   {"run_id", r.run_id},
                                   {"state", hotfire::v1::SessionState_Name(r.state)},
                                   {"records", r.records},
                                   {"samples_processed", r.samples_processed}});
  }
  for (const std::string& why : report.unreadable) log.Error("session_log_unreadable", {{"reason", why}});
  log.Info("recovery", {{"data_dir", store.data_dir()},
                        {"fsync", store.policy().ToString()},
                        {"sessions", recovered},
                        {"failed", static_cast<int64_t>(report.sessions.size()) - recovered},
                        {"unreadable", static_cast<int64_t>(report.unreadable.size())},
                        {"log_bytes", report.log_bytes},
                        {"threads", report.threads},
                        {"milliseconds", static_cast<int64_t>(report.seconds * 1000)}});
}

}  // namespace

int main(int argc, char** argv) {
  hotfire::cmdline::ParseDaemonCommandLine(
      argc, argv,
      {.name = "hotfired",
       .usage = "hotfired --tenants FILE [--listen 127.0.0.1:50051] [--tls_cert C --tls_key K [--tls_client_ca CA]]\n"
                "       hotfired --check_tenants FILE\n"
                "The Hotfire service: detector sessions for test runs over gRPC (advisory: never the interlock).\n"
                "Flags and signals: docs/operations.md; the tenants file: docs/tenants.md.",
       .flags_file = __FILE__});
  if (const std::string path = absl::GetFlag(FLAGS_check_tenants); !path.empty()) return CheckTenants(path);
  const absl::StatusOr<Durations> durations = DurationFlags();
  if (!durations.ok()) {
    std::fprintf(stderr, "hotfired: %s\n", std::string(durations.status().message()).c_str());
    return hotfire::cmdline::kUsageExit;
  }
  // Debian's Abseil is built without NDEBUG, so every Mutex::Lock would also run the deadlock
  // detector's graph bookkeeping (4-6 % of the service's instructions under load). The lock order
  // is documented and tested instead.
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);

  // Signals are taken by one thread with sigwait: blocked here, before any thread starts.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGHUP);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  StructuredLog& log = *new StructuredLog(2, ParseLevel(absl::GetFlag(FLAGS_log_level)));
  grpc_log.store(&log);
  // The log is asynchronous: every way out of main (return, exit) writes what it queued first.
  std::atexit([] {
    if (StructuredLog* queued = grpc_log.load()) (void)queued->Flush(absl::Seconds(5));
  });
  gpr_set_log_function(LogFromGrpc);
  const std::string tenants_path = absl::GetFlag(FLAGS_tenants);
  if (tenants_path.empty()) {
    std::fprintf(stderr, "hotfired: --tenants is required (see docs/tenants.md)\n");
    return 2;
  }
  hotfire::server::TenantRegistry tenants(QuotaDefaultsFromFlags());
  if (absl::Status s = tenants.Load(tenants_path); !s.ok()) {
    std::fprintf(stderr, "hotfired: %s\n", std::string(s.message()).c_str());
    return 2;
  }

  hotfire::server::SessionLimits limits;
  limits.max_batch_samples = absl::GetFlag(FLAGS_max_batch_samples);
  limits.max_channels = absl::GetFlag(FLAGS_max_channels);
  limits.max_detectors = absl::GetFlag(FLAGS_max_detectors);
  limits.max_theta_samples = absl::GetFlag(FLAGS_max_theta_samples);
  limits.replay_buffer_samples = absl::GetFlag(FLAGS_replay_buffer_samples);
  limits.max_events_per_session = absl::GetFlag(FLAGS_max_events_per_session);
  limits.max_watchers_per_session = absl::GetFlag(FLAGS_max_watchers_per_session);
  // A run needs room for one sample, one channel and one detector: 0 would refuse every run
  // (the protocol reads a max_batch_samples of 0 in ServerInfo as "no limit", never meant here).
  for (const auto& [flag, value] : {std::pair<const char*, int32_t>{"max_batch_samples", limits.max_batch_samples},
                                    {"max_channels", limits.max_channels},
                                    {"max_detectors", limits.max_detectors}}) {
    if (value < 1) {
      std::fprintf(stderr, "hotfired: --%s: must be >= 1, got %d\n", flag, value);
      return 2;
    }
  }
  // Metrics: families created here, before any session exists.
  const std::string metrics_listen = absl::GetFlag(FLAGS_metrics_listen);
  std::unique_ptr<hotfire::metrics::ServiceMetrics> metrics;
  // The log outlives main (gRPC's threads may still write): it stops counting drops into the
  // metrics before they go.
  absl::Cleanup forget_log_counter = [&log] { log.SetDropObserver(nullptr); };
  if (!metrics_listen.empty()) {
    hotfire::metrics::MetricsOptions metrics_options;
    metrics_options.nis_window_samples = absl::GetFlag(FLAGS_metrics_nis_window);
    metrics_options.nis_tolerance = absl::GetFlag(FLAGS_metrics_nis_tolerance);
    if (metrics_options.nis_window_samples < 1 || metrics_options.nis_window_samples > 10'000'000) {
      std::fprintf(stderr, "hotfired: --metrics_nis_window must be in [1, 10000000], got %lld\n",
                   static_cast<long long>(metrics_options.nis_window_samples));
      return 2;
    }
    if (!(metrics_options.nis_tolerance >= 1)) {
      std::fprintf(stderr, "hotfired: --metrics_nis_tolerance must be >= 1, got %g\n", metrics_options.nis_tolerance);
      return 2;
    }
    metrics = std::make_unique<hotfire::metrics::ServiceMetrics>(metrics_options);
    hotfire::metrics::RegisterBuildInfo(*metrics->registry(), Version());
    prometheus::Counter& log_dropped = prometheus::BuildCounter()
                                           .Name("hotfire_log_lines_dropped_total")
                                           .Help("Structured log lines dropped because stderr could not keep up")
                                           .Register(*metrics->registry())
                                           .Add({});
    log.SetDropObserver([&log_dropped] { log_dropped.Increment(); });
  }

  hotfire::server::RegistryOptions registry_options;
  registry_options.observers = metrics.get();
  registry_options.idle_timeout = durations->idle_timeout;
  registry_options.closed_retention = durations->closed_retention;
  registry_options.max_sessions_total = absl::GetFlag(FLAGS_max_sessions);
  registry_options.max_watchers_total = absl::GetFlag(FLAGS_max_watchers);
  registry_options.max_page_size = absl::GetFlag(FLAGS_max_page_size);
  absl::StatusOr<std::string> instance_name = InstanceName(absl::GetFlag(FLAGS_instance_name));
  if (!instance_name.ok()) {
    log.Error("bad_flag", {{"flag", "instance_name"}, {"reason", std::string(instance_name.status().message())}});
    return 2;
  }
  registry_options.instance_name = *instance_name;
  std::unique_ptr<hotfire::server::FileSessionStore> store;
  std::unique_ptr<hotfire::archive::RunArchive> archive;
  if (const std::string data_dir = absl::GetFlag(FLAGS_data_dir); !data_dir.empty()) {
    absl::StatusOr<hotfire::journal::FsyncPolicy> policy = hotfire::journal::FsyncPolicy::Parse(absl::GetFlag(FLAGS_fsync));
    if (!policy.ok()) {
      std::fprintf(stderr, "hotfired: --fsync: %s\n", std::string(policy.status().message()).c_str());
      return 2;
    }
    absl::StatusOr<std::unique_ptr<hotfire::server::FileSessionStore>> opened =
        hotfire::server::FileSessionStore::Create(data_dir, *policy);
    if (!opened.ok()) {
      std::fprintf(stderr, "hotfired: %s\n", std::string(opened.status().message()).c_str());
      return 1;
    }
    store = *std::move(opened);
    registry_options.store = store.get();
    // The run archive lives in the same directory, under the same lock.
    hotfire::archive::ArchiveOptions archive_options;
    archive_options.max_age = durations->archive_max_age;
    archive_options.max_bytes = absl::GetFlag(FLAGS_archive_max_bytes);
    absl::StatusOr<std::unique_ptr<hotfire::archive::RunArchive>> archive_opened =
        hotfire::archive::RunArchive::Open(data_dir, archive_options);
    if (!archive_opened.ok()) {
      std::fprintf(stderr, "hotfired: the run archive: %s\n", std::string(archive_opened.status().message()).c_str());
      return absl::IsInvalidArgument(archive_opened.status()) ? 2 : 1;
    }
    archive = *std::move(archive_opened);
    registry_options.forget_only_archived = true;
  }
  hotfire::server::SessionRegistry registry(registry_options, limits);
  if (store != nullptr) {
    const hotfire::server::RecoveryReport report = RecoverSessions(*store, registry, limits, absl::Now());
    LogRecovery(log, *store, report);
  }

  hotfire::service::ServiceOptions service_options;
  service_options.version = Version();
  service_options.max_stream_queue = absl::GetFlag(FLAGS_max_stream_queue);
  service_options.max_message_bytes = absl::GetFlag(FLAGS_max_message_bytes);
  service_options.allow_insecure_tokens_from_any_peer = absl::GetFlag(FLAGS_allow_plaintext_tokens_from_any_peer);
  service_options.require_routing_key = absl::GetFlag(FLAGS_require_routing_key);
  service_options.archive = archive.get();
  if (metrics != nullptr) {  // StreamSamples counts itself (grpc_metrics_interceptor.h)
    hotfire::metrics::ServiceMetrics* counted = metrics.get();
    const hotfire::metrics::RpcLabels stream_rpc{"hotfire.v1.SessionService", "StreamSamples", "bidi_stream"};
    service_options.stream_rpc_started = [counted, stream_rpc] { counted->CountRpcStarted(stream_rpc); };
    service_options.stream_rpc_finished = [counted, stream_rpc](int code, double seconds) {
      counted->CountRpcHandled(stream_rpc, hotfire::metrics::RpcCodeLabel(code), seconds);
    };
  }
  hotfire::service::HotfireService service(service_options, &registry, &tenants, &log);

  std::shared_ptr<grpc::ServerCredentials> credentials;
  const std::string cert = absl::GetFlag(FLAGS_tls_cert), key = absl::GetFlag(FLAGS_tls_key);
  const std::string client_ca = absl::GetFlag(FLAGS_tls_client_ca);
  if (cert.empty() != key.empty()) {
    std::fprintf(stderr, "hotfired: --tls_cert and --tls_key go together\n");
    return 2;
  }
  if (!cert.empty()) {
    for (const std::string& path : {cert, key, client_ca}) {
      if (!path.empty() && !std::ifstream(path).good()) {
        std::fprintf(stderr, "hotfired: cannot read TLS file %s\n", path.c_str());
        return 2;
      }
    }
    auto provider = std::make_shared<grpc::experimental::FileWatcherCertificateProvider>(
        key, cert, client_ca, static_cast<unsigned>(std::max(1, absl::GetFlag(FLAGS_tls_refresh_s))));
    grpc::experimental::TlsServerCredentialsOptions tls(provider);
    tls.watch_identity_key_cert_pairs();
    if (!client_ca.empty()) {
      tls.watch_root_certs();
      tls.set_cert_request_type(GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
    }
    credentials = grpc::experimental::TlsServerCredentials(tls);
  } else if (!client_ca.empty()) {
    std::fprintf(stderr, "hotfired: --tls_client_ca needs --tls_cert and --tls_key\n");
    return 2;
  } else {
    credentials = grpc::InsecureServerCredentials();
  }

  // The /metrics endpoint (civetweb inside prometheus-cpp's Exposer), on its own port.
  std::unique_ptr<prometheus::Exposer> exposer;
  std::shared_ptr<hotfire::metrics::ProcessCollector> process_collector;
  std::shared_ptr<hotfire::metrics::StreamActivityCollector> activity_collector;
  std::shared_ptr<hotfire::metrics::JournalCollector> journal_collector;
  int metrics_port = 0;
  if (metrics != nullptr) {
    try {
      exposer = std::make_unique<prometheus::Exposer>(metrics_listen, 1);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "hotfired: cannot serve metrics on %s: %s\n", metrics_listen.c_str(), e.what());
      return 1;
    }
    hotfire::metrics::StreamActivityOptions activity_options;
    activity_options.stall_after = durations->metrics_stall_after;
    activity_options.rate_tolerance = absl::GetFlag(FLAGS_metrics_rate_tolerance);
    process_collector = std::make_shared<hotfire::metrics::ProcessCollector>();
    activity_collector = std::make_shared<hotfire::metrics::StreamActivityCollector>(&registry, activity_options);
    exposer->RegisterCollectable(metrics->registry());
    exposer->RegisterCollectable(process_collector);
    exposer->RegisterCollectable(activity_collector);
    if (store != nullptr) {  // --data_dir: the session logs' and the commit log's counters
      const hotfire::server::FileSessionStore* stored = store.get();
      journal_collector = std::make_shared<hotfire::metrics::JournalCollector>([stored] { return stored->stats(); });
      exposer->RegisterCollectable(journal_collector);
    }
    const std::vector<int> ports = exposer->GetListeningPorts();
    metrics_port = ports.empty() ? 0 : ports.front();
  }

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(absl::GetFlag(FLAGS_listen), credentials, &port);
  builder.RegisterService(&service);
  if (metrics != nullptr) {
    std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
    interceptors.push_back(std::make_unique<hotfire::metrics::GrpcMetricsInterceptorFactory>(metrics.get()));
    builder.experimental().SetInterceptorCreators(std::move(interceptors));
  }
  builder.SetMaxReceiveMessageSize(static_cast<int>(service_options.max_message_bytes));
  builder.SetMaxSendMessageSize(64 << 20);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, ToMs(durations->keepalive));
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, ToMs(durations->keepalive_timeout));
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS,
                             ToMs(durations->min_ping_interval));
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MAX_PING_STRIKES, 2);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_MS, ToMs(durations->max_connection_age));
  builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_GRACE_MS,
                             ToMs(durations->max_connection_age_grace));
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (server == nullptr || port == 0) {
    std::fprintf(stderr, "hotfired: cannot listen on %s\n", absl::GetFlag(FLAGS_listen).c_str());
    return 1;
  }
  grpc::HealthCheckServiceInterface* health = server->GetHealthCheckService();
  static constexpr const char* kReadiness[] = {"", "hotfire.v1.SessionService"};
  for (const char* name : kReadiness) health->SetServingStatus(name, true);
  health->SetServingStatus("hotfire.liveness", true);  // alive while draining: not to be killed

  log.Info("listening", {{"address", absl::GetFlag(FLAGS_listen)},
                         {"port", port},
                         {"version", Version()},
                         {"tls", !cert.empty()},
                         {"client_certificates", !client_ca.empty()},
                         {"tenants", tenants.tenant_count()},
                         {"instance", registry.options().instance_name},
                         {"boot_id", absl::StrFormat("%08x", registry.boot_id())},
                         {"metrics_port", metrics_port}});
  if (const std::string port_file = absl::GetFlag(FLAGS_port_file); !port_file.empty()) {
    std::ofstream(port_file + ".tmp") << port << "\n";
    std::rename((port_file + ".tmp").c_str(), port_file.c_str());
  }
  if (const std::string port_file = absl::GetFlag(FLAGS_metrics_port_file); !port_file.empty() && metrics_port > 0) {
    std::ofstream(port_file + ".tmp") << metrics_port << "\n";
    std::rename((port_file + ".tmp").c_str(), port_file.c_str());
  }

  // Sweeping and draining are the lifecycle's (session_lifecycle.h); here they are wired to
  // health, the service and the log.
  hotfire::server::SystemClock clock;
  hotfire::server::LifecycleOptions lifecycle_options;
  lifecycle_options.drain_timeout = durations->drain_timeout;
  lifecycle_options.build_version = Version();
  lifecycle_options.keep_open_sessions = store != nullptr;
  if (store != nullptr) lifecycle_options.data_dir_failing = [&store] { return store->failing(); };
  hotfire::server::LifecycleEvents lifecycle_events;
  lifecycle_events.readiness = [health](bool ready) {
    for (const char* name : kReadiness) health->SetServingStatus(name, ready);
  };
  lifecycle_events.data_dir = [&log, &store](bool failing) {
    if (failing) {
      log.Error("data_dir_failing", {{"data_dir", store->data_dir()}});
    } else {
      log.Info("data_dir_writable_again", {{"data_dir", store->data_dir()}});
    }
  };
  lifecycle_events.swept = [&log, &archive](const hotfire::server::Housekeeper::Pass& pass) {
    LogHousekeeping(log, pass, archive.get());
  };
  lifecycle_events.drain_started = [&service](absl::Time deadline) { service.StartDraining(deadline); };
  hotfire::server::SessionLifecycle lifecycle(&registry, archive.get(), &clock, lifecycle_options,
                                              std::move(lifecycle_events));
  lifecycle.StartSweeping();

  // interval:N: the session logs are synced at least every N.
  absl::Notification stop_syncing;
  std::thread syncer;
  if (store != nullptr && store->policy().mode == hotfire::journal::FsyncMode::kInterval) {
    syncer = std::thread([&] {
      const absl::Duration period = std::max(absl::Milliseconds(1), store->policy().interval / 2);
      while (!stop_syncing.WaitForNotificationWithTimeout(period)) store->SyncDue(absl::Now());
    });
  }

  // Signals until the first SIGTERM/SIGINT.
  for (;;) {
    int sig = 0;
    sigwait(&signals, &sig);
    if (sig == SIGHUP) {
      absl::Status s = tenants.Load(tenants_path);
      if (s.ok()) {
        log.Info("tenants_reloaded", {{"path", tenants_path}, {"tenants", tenants.tenant_count()}});
      } else {
        log.Error("tenants_reload_refused", {{"path", tenants_path}, {"reason", std::string(s.message())}});
      }
      continue;
    }
    break;
  }

  // A second SIGTERM/SIGINT ends the drain's wait.
  std::thread second_signal([&] {
    int sig = 0;
    while (sigwait(&signals, &sig) == 0) {
      if (sig == SIGTERM || sig == SIGINT) {
        lifecycle.Hurry();
        return;
      }
    }
  });
  second_signal.detach();
  const hotfire::server::DrainReport drained = lifecycle.Drain();
  LogDrain(log, drained, store.get());
  server->Shutdown(absl::ToChronoTime(absl::Now() + absl::Seconds(5)));
  server->Wait();
  lifecycle.StopSweeping();
  stop_syncing.Notify();
  if (syncer.joinable()) syncer.join();
  log.Info("stopped", {{"sessions_lost", drained.kept ? int64_t{0} : static_cast<int64_t>(drained.unfinished.size())}});
  return 0;
}
