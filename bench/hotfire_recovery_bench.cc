// hotfire_recovery_bench: how long hotfired --data_dir takes to recover its open sessions at
// start (docs/durability.md, "Recovery time"). Writes `--sessions` session logs of `--minutes`
// of 1 kHz samples each through the real registry and store (the reference run's configuration
// and recording, cycled in time), drops everything as a crash would, then times
// RecoverSessions on the same directory. The anchor, measured in the same run: the engine alone
// (RunMonitor::StepBatch) over one session's samples, scaled to all of them and divided by the
// threads, i.e. what replay would cost if reading and parsing the logs and the session's own
// bookkeeping were free.
//
//   hotfire_recovery_bench --sessions 150 --minutes 10 --data_dir /var/tmp/hotfire-recovery
#include <sys/resource.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "google/protobuf/util/json_util.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/formats/run_config_proto.h"
#include "hotfire/run_monitor.h"
#include "hotfire/server/file_session_store.h"
#include "hotfire/server/session_recovery.h"
#include "hotfire/server/session_registry.h"

ABSL_FLAG(int32_t, sessions, 150, "open sessions to recover");
ABSL_FLAG(double, minutes, 10, "minutes of 1 kHz samples in each session");
ABSL_FLAG(int32_t, batch, 100, "samples per batch (one log record each)");
ABSL_FLAG(int32_t, threads, 0, "recovery threads (0: one per core)");
ABSL_FLAG(std::string, data_dir, "/var/tmp/hotfire-recovery-bench", "made empty, then written and recovered");
ABSL_FLAG(std::string, config, HOTFIRE_SOURCE_DIR "/configs/reference_run.json", "run configuration");
ABSL_FLAG(std::string, recording, HOTFIRE_SOURCE_DIR "/tests/data/reference_run/recording.csv",
          "recording cycled to fill the sessions");

namespace {

using namespace hotfire;  // NOLINT: a benchmark program

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

class NullSink final : public server::StreamSink {
 public:
  void Send(v1::StreamResponse) override {}
  void End(absl::Status) override {}
};

// Samples [first, first + n) of the cycled recording at 1 kHz.
v1::SampleBatch MakeBatch(const Recording& recording, int64_t first, int64_t n) {
  v1::SampleBatch batch;
  batch.set_first_sequence(first);
  std::vector<v1::Column*> columns;
  for (const std::string& name : recording.channel_names) {
    v1::Column* column = batch.add_columns();
    column->set_channel(name);
    columns.push_back(column);
  }
  const int64_t size = recording.size();
  for (int64_t i = first; i < first + n; ++i) {
    batch.add_t_ns(1'000'000 * (i + 1));
    for (size_t c = 0; c < columns.size(); ++c) columns[c]->add_values(recording.columns[c][i % size]);
  }
  return batch;
}

}  // namespace

int main(int argc, char** argv) {
  absl::ParseCommandLine(argc, argv);
  const int sessions = absl::GetFlag(FLAGS_sessions);
  const int64_t samples = static_cast<int64_t>(absl::GetFlag(FLAGS_minutes) * 60'000);
  const int64_t batch = absl::GetFlag(FLAGS_batch);
  const std::string dir = absl::GetFlag(FLAGS_data_dir);
  absl::StatusOr<Recording> recording = formats::ReadRecordingCsv(absl::GetFlag(FLAGS_recording));
  v1::RunConfig config;
  std::string text;
  {
    std::FILE* f = std::fopen(absl::GetFlag(FLAGS_config).c_str(), "rb");
    char buffer[65536];
    for (size_t n; f != nullptr && (n = std::fread(buffer, 1, sizeof buffer, f)) > 0;) text.append(buffer, n);
    if (f != nullptr) std::fclose(f);
  }
  if (!recording.ok() || !google::protobuf::util::JsonStringToMessage(text, &config).ok()) {
    std::fprintf(stderr, "cannot read the recording or the configuration\n");
    return 1;
  }
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);

  // 1. Write the logs through the real registry and store, as a live server would.
  const auto write_start = std::chrono::steady_clock::now();
  {
    absl::StatusOr<std::unique_ptr<server::FileSessionStore>> store =
        server::FileSessionStore::Create(dir, journal::FsyncPolicy{journal::FsyncMode::kNone});
    if (!store.ok()) {
      std::fprintf(stderr, "%s\n", std::string(store.status().message()).c_str());
      return 1;
    }
    server::RegistryOptions options;
    options.store = store->get();
    options.max_sessions_total = sessions + 1;
    server::SessionRegistry registry(options, {});
    server::TenantAllowance allowance;
    allowance.max_open_sessions = sessions + 1;
    std::atomic<int> next{0};
    std::atomic<bool> failed{false};
    const auto work = [&] {
      NullSink sink;
      for (int s = next++; s < sessions; s = next++) {
        v1::CreateSessionRequest request;
        request.set_run_id(absl::StrCat("bench-", s));
        *request.mutable_config() = config;
        request.mutable_config()->clear_run_id();
        absl::StatusOr<server::SessionRegistry::CreateResult> created =
            registry.Create("bench", allowance, request, absl::Now());
        if (!created.ok()) {
          std::fprintf(stderr, "%s\n", created.status().ToString().c_str());
          failed = true;
          return;
        }
        v1::Attach attach;
        attach.set_session_id(created->session->session_id());
        const uint64_t id = *created->session->Attach(attach, &sink, {}, absl::Now());
        for (int64_t first = 0; first < samples; first += batch) {
          (void)created->session->ProcessBatch(id, MakeBatch(*recording, first, std::min(batch, samples - first)),
                                               absl::Now());
        }
      }
    };
    std::thread helper(work);
    work();
    helper.join();
    if (failed) return 1;
  }  // the crash: nothing closed
  const double write_s = Seconds(write_start);

  // 2. The anchor: the engine alone over one session's samples.
  double engine_s = 0;
  {
    absl::StatusOr<RunConfig> core = formats::RunConfigFromProto(config);
    absl::StatusOr<RunMonitor> monitor = RunMonitor::Create(*core);
    std::vector<DetectorOutput> outputs;
    std::vector<AlarmEvent> events;
    const auto start = std::chrono::steady_clock::now();
    for (int64_t first = 0; first < samples; first += batch) {
      const v1::SampleBatch b = MakeBatch(*recording, first, std::min(batch, samples - first));
      std::vector<std::span<const double>> columns;
      for (const ChannelConfig& channel : core->channels) {
        for (const v1::Column& c : b.columns()) {
          if (c.channel() == channel.name) columns.emplace_back(c.values().data(), c.values_size());
        }
      }
      outputs.clear();
      monitor->StepBatch(std::span<const int64_t>(b.t_ns().data(), b.t_ns_size()), columns, &outputs, &events);
    }
    engine_s = Seconds(start);
  }

  // 3. Recover.
  absl::StatusOr<std::unique_ptr<server::FileSessionStore>> store = server::FileSessionStore::Create(dir, {});
  server::RegistryOptions options;
  options.store = store->get();
  options.max_sessions_total = sessions + 1;
  server::SessionRegistry registry(options, {});
  const server::RecoveryReport report =
      server::RecoverSessions(**store, registry, {}, absl::Now(), absl::GetFlag(FLAGS_threads));
  int recovered = 0;
  for (const server::RecoveredSession& r : report.sessions) recovered += r.status.ok() && r.samples_processed == samples;
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const double engine_all = engine_s * sessions / report.threads;
  std::printf("sessions %d x %lld samples (%d detectors, batches of %lld), logs %.1f MB, written in %.1f s\n", sessions,
              static_cast<long long>(samples), config.detectors_size(), static_cast<long long>(batch),
              report.log_bytes / 1e6, write_s);
  std::printf("recovered %d of %d in %.2f s on %d threads (%.0f ns per sample per thread); peak RSS %.0f MB\n",
              recovered, sessions, report.seconds, report.threads,
              report.seconds * 1e9 * report.threads / (static_cast<double>(samples) * sessions),
              usage.ru_maxrss / 1024.0);
  std::printf("anchor, the engine alone over the same samples on as many threads: %.2f s (%.0f ns per sample); "
              "recovery / anchor = %.2f\n",
              engine_all, engine_s * 1e9 / static_cast<double>(samples), report.seconds / engine_all);
  return recovered == sessions ? 0 : 1;
}
