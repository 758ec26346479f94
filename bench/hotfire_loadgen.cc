// hotfire_loadgen: the service's load generator. It starts, as child processes on loopback
// ports, hotfired (with a temporary tenants file and generated writer tokens) and
// hotfire_noop_server (the transport's ceiling: same messages, same response sizes, no
// detection), runs the same scenario against each in the same run, alternating, and reports
// Hotfire as a ratio of the no-op. Every session has its own gRPC channel, hence its own TCP
// connection, as separate benches would.
//
//   --mode=throughput --sessions=1,2,4 --batch=20,100,1000 --seconds=5
//       every session streams as fast as it can with --window batches unacknowledged; samples/s.
//   --mode=paced --sessions=500 --batch=50 --rate_hz=1000 --seconds=10 [--sweep]
//       a batch per session every batch/rate s on a fixed timetable, staggered across sessions;
//       batch round trip from its scheduled send time to its acknowledgement (p50/p99/max),
//       alarm latency of the sessions with an injected fault (--alarm_every), samples/s, and
//       hotfired's RSS. --sweep raises the sessions through --sweep_sessions until p99 exceeds
//       --p99_limit_ms and reports the largest count that held, per server.
//   --mode=memory --sessions=200 --memory_samples=31000
//       hotfired's RSS with 0 sessions, after creating N and after streaming --memory_samples
//       into each (past every window and the replay buffer): bytes per session.
//
// Output: a table on stdout and, with --json=FILE, every figure. Both servers are stopped
// (SIGTERM, then SIGKILL) at the end, on error and on SIGINT/SIGTERM; they also die with this
// process (PR_SET_PDEATHSIG).
//
// The client shares the machine with the servers: on a 2-core machine its own CPU time (building
// batches, parsing every sample's outputs) is taken from the server's. The figures say what a
// client and server on one machine achieve, which is a lower bound of the server alone.
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "google/protobuf/struct.pb.h"
#include "google/protobuf/util/json_util.h"
#include "grpcpp/grpcpp.h"
#include "hotfire/auth/token_hash.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/v1/session_service.grpc.pb.h"
#include "hotfire/v1/tenants.pb.h"
#include "loadgen_processes.h"
#include "loadgen_stream.h"
#include "loadgen_workload.h"

ABSL_FLAG(std::string, mode, "throughput", "throughput, paced or memory");
ABSL_FLAG(std::string, sessions, "1,2,4", "concurrent sessions; a comma-separated list runs each");
ABSL_FLAG(std::string, batch, "20,100,1000", "samples per batch; a list runs each (paced: the first)");
ABSL_FLAG(double, seconds, 5, "measured time per scenario, s");
ABSL_FLAG(double, warmup_s, 2, "time before measuring, s (detectors calibrate, connections settle)");
ABSL_FLAG(int32_t, repeat, 1, "throughput: runs of each scenario per server (alternating which goes first); the median is reported");
ABSL_FLAG(int32_t, window, 8, "throughput: batches unacknowledged per stream at most");
ABSL_FLAG(double, rate_hz, 1000, "paced: samples per second per session");
ABSL_FLAG(bool, sweep, false, "paced: raise the sessions through --sweep_sessions until p99 > --p99_limit_ms");
ABSL_FLAG(std::string, sweep_sessions, "100,250,500,750,1000,1500,2000,2500,3000,4000", "paced --sweep: counts");
ABSL_FLAG(double, p99_limit_ms, 10, "paced --sweep: the p99 round trip a session count must hold");
ABSL_FLAG(int32_t, alarm_every, 10, "paced: every k-th session injects a pulsed step on p_out (0: none)");
ABSL_FLAG(double, fault_offset_pa, 50'000, "paced: the step added to p_out while a pulse is on, Pa");
ABSL_FLAG(double, fault_start_s, 3, "paced: the first pulse starts this long into a session's samples, s");
ABSL_FLAG(double, fault_period_s, 4, "paced: a pulse every this long, s");
ABSL_FLAG(double, fault_on_s, 2, "paced: each pulse lasts this long, s");
ABSL_FLAG(int32_t, scheduler_threads, 1, "paced: threads walking the send timetable");
ABSL_FLAG(int64_t, memory_samples, 31'000, "memory: samples streamed into each session (> replay buffer)");
ABSL_FLAG(std::string, targets, "noop,hotfire",
          "servers to run against, a list of: noop, hotfire (sessions in memory), durable (hotfired with --data_dir "
          "in the work directory, --fsync from --server_args, default batch)");
ABSL_FLAG(std::string, hotfired, HOTFIRE_HOTFIRED_PATH, "hotfired executable");
ABSL_FLAG(std::string, noop_server, HOTFIRE_NOOP_SERVER_PATH, "hotfire_noop_server executable");
ABSL_FLAG(std::string, recording, HOTFIRE_SOURCE_DIR "/tests/data/reference_run/recording.csv", "samples to loop");
ABSL_FLAG(std::string, config, HOTFIRE_SOURCE_DIR "/configs/reference_run.json", "run configuration (2 first detectors)");
ABSL_FLAG(double, steady_from_s, 6, "start of the looped, fault-free part of the recording, s");
ABSL_FLAG(double, steady_to_s, 36, "end of the looped part, s");
ABSL_FLAG(int32_t, tenants, 0,
          "tenants sessions are spread over (0: one per session in throughput mode, else as few as the "
          "server's per-tenant sample-rate cap allows)");
ABSL_FLAG(std::string, json, "", "write every figure to this JSON file");
ABSL_FLAG(std::string, work_dir, "", "directory for the tenants file and server logs (default: a new temp dir)");
ABSL_FLAG(std::string, server_args, "", "extra hotfired flags, space-separated");
ABSL_FLAG(std::string, write_workload_csv, "",
          "write the samples of a faulted session (--workload_samples of them) as a recording CSV and its "
          "configuration as FILE.json, for `hotfire detect`, and exit");
ABSL_FLAG(int64_t, workload_samples, 20'000, "with --write_workload_csv: samples to write");

namespace hotfire::bench {
namespace {

constexpr double kMs = 1e6;

struct Percentiles {
  int64_t count = 0;
  double p50_ms = NAN, p99_ms = NAN, max_ms = NAN;
};

// Nearest-rank percentiles; an unacknowledged batch is an infinite round trip.
Percentiles Summarize(std::vector<int64_t> ns, int64_t infinite = 0) {
  Percentiles p;
  for (int64_t i = 0; i < infinite; ++i) ns.push_back(INT64_MAX);
  p.count = static_cast<int64_t>(ns.size());
  if (ns.empty()) return p;
  std::sort(ns.begin(), ns.end());
  auto at = [&](double q) {
    const size_t rank = static_cast<size_t>(std::ceil(q * static_cast<double>(ns.size())));
    const int64_t v = ns[std::clamp<size_t>(rank, 1, ns.size()) - 1];
    return v == INT64_MAX ? INFINITY : static_cast<double>(v) / kMs;
  };
  p.p50_ms = at(0.50);
  p.p99_ms = at(0.99);
  p.max_ms = at(1.0);
  return p;
}

struct CellResult {
  std::string target, mode;
  int sessions = 0, batch = 0, tenants = 0, repeat = 0;
  double seconds = 0;
  double samples_per_s = 0;
  Percentiles rtt, lag, alarm_send, alarm_sample;
  int64_t unacked = 0, raised = 0, rejected = 0, output_mismatch = 0;
  int64_t rss_before = -1, rss_created = -1, rss_end = -1;
  double create_s = 0;
  // CPU per sample over the measured time (throughput) or the whole timetable (paced), us.
  double server_cpu_us_per_sample = NAN, client_cpu_us_per_sample = NAN;
  int errors = 0;
  std::string first_error;
  bool held = true;  // paced: p99 within the limit, nothing lost, no error
};

// A running server and how to talk to it.
struct Target {
  std::string name;
  std::unique_ptr<ServerProcess> process;
  std::vector<std::string> tokens;  // one writer token per tenant
  double tenant_rate_cap = 0;       // samples/s a tenant may declare (0: none)
  std::string address() const { return absl::StrCat("127.0.0.1:", process->port()); }
};

std::string RandomToken() {
  std::random_device device;
  std::string token = "loadgen-";
  for (int i = 0; i < 4; ++i) absl::StrAppend(&token, absl::Hex(device(), absl::kZeroPad8));
  return token;
}

std::vector<int> ParseList(const std::string& text, const char* flag) {
  std::vector<int> values;
  for (absl::string_view part : absl::StrSplit(text, ',', absl::SkipEmpty())) {
    int v = 0;
    if (!absl::SimpleAtoi(part, &v) || v < 1) {
      std::fprintf(stderr, "hotfire_loadgen: --%s: '%s' is not a positive integer\n", flag, std::string(part).c_str());
      std::exit(2);
    }
    values.push_back(v);
  }
  return values;
}

std::unique_ptr<grpc::ClientContext> Context(const std::string& token) {
  auto context = std::make_unique<grpc::ClientContext>();
  context->AddMetadata("authorization", absl::StrCat("Bearer ", token));
  context->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  return context;
}

// A separate connection per session: a channel argument unique to it keeps gRPC from sharing
// the subchannel (and its TCP connection) between channels to the same address.
std::shared_ptr<grpc::Channel> NewChannel(const std::string& address) {
  static std::atomic<int> next{0};
  grpc::ChannelArguments args;
  args.SetInt("hotfire.loadgen.connection", next.fetch_add(1));
  args.SetMaxReceiveMessageSize(-1);
  return grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args);
}

class Runner {
 public:
  Runner(const Workload* workload, std::string work_dir) : workload_(workload), work_dir_(std::move(work_dir)) {}

  // Starts both servers (the tenants file has `tenants` tenants, a writer token each).
  absl::Status StartServers(const std::vector<std::string>& names, int tenants) {
    for (const std::string& name : names) {
      Target target;
      target.name = name;
      const std::string port_file = absl::StrCat(work_dir_, "/", name, ".port");
      const std::string log = absl::StrCat(work_dir_, "/", name, ".log");
      std::vector<std::string> argv;
      const bool hotfired = name == "hotfire" || name == "durable";
      if (hotfired) {
        v1::TenantsFile file;
        for (int t = 0; t < tenants; ++t) {
          target.tokens.push_back(RandomToken());
          v1::Tenant& tenant = *file.add_tenants();
          tenant.set_name(absl::StrCat("load", t));
          v1::TenantToken& token = *tenant.add_tokens();
          token.set_sha256(auth::HashToken(target.tokens.back()));
          token.set_role(v1::ROLE_WRITER);
          token.set_label(absl::StrCat("hotfire_loadgen writer ", t));
          // As high as they go: the server caps them (hotfired's flags raise the caps they can).
          tenant.mutable_quotas()->set_max_open_sessions(1'000'000);
          tenant.mutable_quotas()->set_max_samples_per_second(1e12);
          tenant.mutable_quotas()->set_max_detectors_per_session(32);
        }
        std::string json;
        google::protobuf::util::JsonPrintOptions options;
        options.add_whitespace = true;
        if (auto s = google::protobuf::util::MessageToJsonString(file, &json, options); !s.ok()) {
          return absl::InternalError(s.ToString());
        }
        const std::string tenants_path = absl::StrCat(work_dir_, "/tenants.json");
        std::ofstream(tenants_path) << json;
        argv = {absl::GetFlag(FLAGS_hotfired), "--listen=127.0.0.1:0", "--metrics_listen=127.0.0.1:0",
                absl::StrCat("--port_file=", port_file),
                absl::StrCat("--tenants=", tenants_path), "--max_sessions=100000", "--idle_timeout_s=3600",
                "--closed_retention_s=1", "--drain_timeout_s=1", "--max_tenant_open_sessions=100000"};
        if (name == "durable") {
          const std::string data_dir = absl::StrCat(work_dir_, "/data");
          std::error_code error;
          std::filesystem::create_directories(data_dir, error);
          if (error) return absl::InternalError(absl::StrCat("cannot create ", data_dir, ": ", error.message()));
          argv.push_back(absl::StrCat("--data_dir=", data_dir));
          argv.push_back(absl::StrCat("--instance_name=durable"));
        }
        for (absl::string_view extra : absl::StrSplit(absl::GetFlag(FLAGS_server_args), ' ', absl::SkipEmpty())) {
          argv.emplace_back(extra);
        }
      } else {
        target.tokens.push_back(RandomToken());
        argv = {absl::GetFlag(FLAGS_noop_server), "--listen=127.0.0.1:0", absl::StrCat("--port_file=", port_file),
                absl::StrCat("--detectors=", workload_->config().detectors_size())};
      }
      absl::StatusOr<std::unique_ptr<ServerProcess>> process = ServerProcess::Start(name, argv, log, port_file);
      if (!process.ok()) return process.status();
      target.process = *std::move(process);
      if (hotfired) {
        // The per-tenant sample-rate cap: sessions are spread over tenants to stay under it.
        v1::ServerInfo info;
        auto stub = v1::SessionService::NewStub(NewChannel(target.address()));
        grpc::Status status = stub->GetServerInfo(Context(target.tokens[0]).get(), {}, &info);
        if (!status.ok()) return absl::UnavailableError(absl::StrCat("GetServerInfo: ", status.error_message()));
        target.tenant_rate_cap = info.limits().max_samples_per_second();
        std::printf("hotfired (%s) %s on port %d (pid %d); per-tenant sample-rate cap %.0f samples/s\n",
                    name.c_str(), info.version().c_str(), target.process->port(), target.process->pid(),
                    target.tenant_rate_cap);
      } else {
        std::printf("hotfire_noop_server on port %d (pid %d)\n", target.process->port(), target.process->pid());
      }
      targets_.push_back(std::move(target));
    }
    return absl::OkStatus();
  }

  std::vector<Target>& targets() { return targets_; }

  // Tenants a scenario's sessions are spread over.
  // `few` false (throughput): a tenant per session, since the cap throttles actual rates too.
  int TenantsFor(const Target& target, int sessions, bool few) const {
    const int available = static_cast<int>(target.tokens.size());
    int k = absl::GetFlag(FLAGS_tenants);
    if (k <= 0) {
      if (!few) {
        k = sessions;
      } else if (target.tenant_rate_cap > 0) {
        k = static_cast<int>(std::ceil(sessions * absl::GetFlag(FLAGS_rate_hz) / target.tenant_rate_cap));
      } else {
        k = 1;
      }
    }
    return std::clamp(k, 1, available);
  }

  // One scenario against one server. `paced` false: window mode (throughput, or memory with
  // sample_limit > 0).
  CellResult Run(Target& target, const std::string& mode, int sessions, int batch, int64_t sample_limit) {
    const bool paced = mode == "paced";
    CellResult r;
    r.target = target.name;
    r.mode = mode;
    r.sessions = sessions;
    r.batch = batch;
    r.tenants = TenantsFor(target, sessions, /*few=*/mode != "throughput");
    r.seconds = absl::GetFlag(FLAGS_seconds);
    r.rss_before = target.process->RssBytes();

    // Sessions.
    auto control = v1::SessionService::NewStub(NewChannel(target.address()));
    std::vector<std::string> ids;
    const absl::Time create_start = absl::Now();
    for (int i = 0; i < sessions; ++i) {
      v1::CreateSessionRequest request;
      request.set_run_id(absl::StrCat("load-", ::getpid(), "-", cell_, "-", i));
      *request.mutable_config() = workload_->config();
      request.mutable_config()->set_run_id(request.run_id());
      request.mutable_record()->set_bench("hotfire_loadgen");
      v1::CreateSessionResponse response;
      grpc::Status status = control->CreateSession(Context(Token(target, i, r.tenants)).get(), request, &response);
      if (!status.ok()) {
        r.errors = 1;
        r.first_error = absl::StrCat("CreateSession ", i, ": ", status.error_message());
        r.held = false;
        CloseSessions(target, *control, ids, r.tenants);
        return r;
      }
      ids.push_back(response.session().session_id());
    }
    r.create_s = absl::ToDoubleSeconds(absl::Now() - create_start);
    ++cell_;

    // Streams.
    StreamGroup group;
    std::vector<std::unique_ptr<LoadStream>> streams;
    const int every = absl::GetFlag(FLAGS_alarm_every);
    const double rate = absl::GetFlag(FLAGS_rate_hz);
    for (int i = 0; i < sessions; ++i) {
      StreamPlan plan;
      plan.kind = paced ? StreamPlan::Kind::kPaced : StreamPlan::Kind::kWindow;
      plan.batch = batch;
      plan.window = absl::GetFlag(FLAGS_window);
      plan.sample_limit = sample_limit;
      if (paced && every > 0 && i % every == 0) {
        plan.fault.period = static_cast<int64_t>(absl::GetFlag(FLAGS_fault_period_s) * rate);
        plan.fault.on = static_cast<int64_t>(absl::GetFlag(FLAGS_fault_on_s) * rate);
        // Staggered, so that the alarms of different sessions do not all fall in one instant.
        plan.fault.start = static_cast<int64_t>(absl::GetFlag(FLAGS_fault_start_s) * rate) +
                           (static_cast<int64_t>(i) * 397) % std::max<int64_t>(1, plan.fault.period);
        plan.fault.offset_pa = absl::GetFlag(FLAGS_fault_offset_pa);
      }
      streams.push_back(std::make_unique<LoadStream>(&group, NewChannel(target.address()), Token(target, i, r.tenants),
                                                     ids[i], workload_, plan));
    }
    for (auto& s : streams) s->Start();
    if (!group.WaitAttached(sessions, absl::Seconds(60))) {
      r.errors = std::max(1, group.errors());
      r.first_error = absl::StrCat("not every stream attached: ", group.first_error());
    }
    r.rss_created = target.process->RssBytes();

    const double seconds = absl::GetFlag(FLAGS_seconds), warmup = absl::GetFlag(FLAGS_warmup_s);
    auto cpu_per_sample = [&](double server0, double client0, int64_t samples) {
      if (samples <= 0) return;
      r.server_cpu_us_per_sample = (target.process->CpuSeconds() - server0) * 1e6 / static_cast<double>(samples);
      r.client_cpu_us_per_sample = (ProcessCpuSeconds(0) - client0) * 1e6 / static_cast<double>(samples);
    };
    if (r.errors == 0 && paced) {
      const double server0 = target.process->CpuSeconds(), client0 = ProcessCpuSeconds(0);
      const int64_t a0 = SumAcked(streams);
      RunTimetable(streams, batch, rate, warmup, seconds);
      WaitDrained(streams, absl::Seconds(5));
      cpu_per_sample(server0, client0, SumAcked(streams) - a0);
    } else if (r.errors == 0 && sample_limit > 0) {
      for (auto& s : streams) s->Go();
      const absl::Time deadline = absl::Now() + absl::Seconds(300);
      while (absl::Now() < deadline && !AllAcked(streams, sample_limit)) absl::SleepFor(absl::Milliseconds(50));
    } else if (r.errors == 0) {
      for (auto& s : streams) s->Go();
      absl::SleepFor(absl::Seconds(warmup));
      const double server0 = target.process->CpuSeconds(), client0 = ProcessCpuSeconds(0);
      const int64_t a0 = SumAcked(streams), t0 = NowNs();
      absl::SleepFor(absl::Seconds(seconds));
      const int64_t a1 = SumAcked(streams), t1 = NowNs();
      cpu_per_sample(server0, client0, a1 - a0);
      r.samples_per_s = static_cast<double>(a1 - a0) / (static_cast<double>(t1 - t0) / 1e9);
    }
    for (auto& s : streams) s->StopSending();
    WaitDrained(streams, absl::Seconds(5));
    r.rss_end = target.process->RssBytes();
    for (auto& s : streams) s->Close();
    bool all_done = group.WaitDone(sessions, absl::Seconds(20));
    if (!all_done) {
      for (auto& s : streams) s->Cancel();
      all_done = group.WaitDone(sessions, absl::Seconds(20));
    }
    if (group.errors() > r.errors) {
      r.errors = group.errors();
      if (r.first_error.empty()) r.first_error = group.first_error();
    }

    // Figures.
    std::vector<int64_t> rtt, lag, alarm_send, alarm_sample;
    int64_t measured_samples = 0;
    for (auto& s : streams) {
      StreamStats st = s->TakeStats();
      rtt.insert(rtt.end(), st.rtt_ns.begin(), st.rtt_ns.end());
      lag.insert(lag.end(), st.lag_ns.begin(), st.lag_ns.end());
      alarm_send.insert(alarm_send.end(), st.alarm_send_ns.begin(), st.alarm_send_ns.end());
      alarm_sample.insert(alarm_sample.end(), st.alarm_sample_ns.begin(), st.alarm_sample_ns.end());
      r.unacked += st.unacked_measured;
      r.raised += st.raised_events;
      r.rejected += st.rejected_batches;
      measured_samples += st.measured_samples;
      // Every acknowledged sample's outputs must have come back, once.
      if (st.output_samples != st.acked_samples) ++r.output_mismatch;
    }
    if (paced) {
      r.rtt = Summarize(rtt, r.unacked);
      r.lag = Summarize(lag);
      r.alarm_send = Summarize(alarm_send);
      r.alarm_sample = Summarize(alarm_sample);
      r.samples_per_s = static_cast<double>(measured_samples) / seconds;
      r.held = r.errors == 0 && r.unacked == 0 && r.rejected == 0 && r.output_mismatch == 0 &&
               r.rtt.p99_ms <= absl::GetFlag(FLAGS_p99_limit_ms);
    }
    if (all_done) {
      streams.clear();
    } else {
      // A reactor gRPC has not finished with must not be destroyed: leak it, and say so.
      for (auto& s : streams) (void)s.release();
      r.errors = std::max(r.errors, 1);
      if (r.first_error.empty()) r.first_error = "streams did not finish within 40 s of closing";
    }
    CloseSessions(target, *control, ids, r.tenants);
    return r;
  }

 private:
  std::string Token(const Target& target, int session, int tenants) const {
    return target.tokens[static_cast<size_t>(session % tenants)];
  }

  void CloseSessions(const Target& target, v1::SessionService::Stub& control, const std::vector<std::string>& ids,
                     int tenants) {
    for (size_t i = 0; i < ids.size(); ++i) {
      v1::CloseSessionRequest request;
      request.set_session_id(ids[i]);
      request.set_reason("hotfire_loadgen scenario done");
      v1::CloseSessionResponse response;
      control.CloseSession(Context(Token(target, static_cast<int>(i), tenants)).get(), request, &response);
    }
  }

  // The paced timetable: session i sends batch k at start + k * period + i * period / N, so
  // the sessions' sends are spread evenly over each period. A late scheduler sends at once;
  // the lateness is in the round trip (measured from the timetable) and reported as lag.
  void RunTimetable(std::vector<std::unique_ptr<LoadStream>>& streams, int batch, double rate, double warmup,
                    double seconds) {
    const int n = static_cast<int>(streams.size());
    const int64_t period = static_cast<int64_t>(batch / rate * 1e9);
    const int64_t start = NowNs() + 100'000'000;
    const int64_t from = start + static_cast<int64_t>(warmup * 1e9);
    const int64_t to = from + static_cast<int64_t>(seconds * 1e9);
    for (auto& s : streams) s->SetMeasureWindow(from, to);
    const int threads = std::clamp(absl::GetFlag(FLAGS_scheduler_threads), 1, n);
    std::vector<std::thread> schedulers;
    for (int j = 0; j < threads; ++j) {
      schedulers.emplace_back([&, j] {
        for (int64_t k = 0;; ++k) {
          const int64_t base = start + k * period;
          if (base >= to) return;
          for (int i = j; i < n; i += threads) {
            const int64_t due = base + static_cast<int64_t>(i) * period / n;
            if (due >= to) return;
            if (due > NowNs()) SleepUntilNs(due);
            streams[i]->Schedule(due);
          }
        }
      });
    }
    for (std::thread& t : schedulers) t.join();
  }

  static int64_t SumAcked(const std::vector<std::unique_ptr<LoadStream>>& streams) {
    int64_t sum = 0;
    for (const auto& s : streams) sum += s->acked_samples();
    return sum;
  }
  static bool AllAcked(const std::vector<std::unique_ptr<LoadStream>>& streams, int64_t limit) {
    for (const auto& s : streams) {
      if (s->acked_samples() < limit) return false;
    }
    return true;
  }
  static void WaitDrained(const std::vector<std::unique_ptr<LoadStream>>& streams, absl::Duration timeout) {
    const absl::Time deadline = absl::Now() + timeout;
    for (const auto& s : streams) {
      while (!s->Drained() && absl::Now() < deadline) absl::SleepFor(absl::Milliseconds(5));
    }
  }

  const Workload* workload_;
  std::string work_dir_;
  std::vector<Target> targets_;
  int cell_ = 0;
};

// ---------------------------------------------------------------------------------------------
// Reporting

google::protobuf::Value Number(double v) {
  google::protobuf::Value value;
  if (std::isfinite(v)) {
    value.set_number_value(v);
  } else if (std::isnan(v)) {
    value.set_null_value(google::protobuf::NULL_VALUE);
  } else {
    value.set_string_value(v > 0 ? "inf" : "-inf");
  }
  return value;
}
google::protobuf::Value Text(const std::string& v) {
  google::protobuf::Value value;
  value.set_string_value(v);
  return value;
}
google::protobuf::Value PercentilesValue(const Percentiles& p) {
  google::protobuf::Value value;
  auto& f = *value.mutable_struct_value()->mutable_fields();
  f["count"] = Number(static_cast<double>(p.count));
  f["p50_ms"] = Number(p.p50_ms);
  f["p99_ms"] = Number(p.p99_ms);
  f["max_ms"] = Number(p.max_ms);
  return value;
}

google::protobuf::Value CellValue(const CellResult& r) {
  google::protobuf::Value value;
  auto& f = *value.mutable_struct_value()->mutable_fields();
  f["target"] = Text(r.target);
  f["mode"] = Text(r.mode);
  f["sessions"] = Number(r.sessions);
  f["batch"] = Number(r.batch);
  f["tenants"] = Number(r.tenants);
  f["repeat"] = Number(r.repeat);
  f["seconds"] = Number(r.seconds);
  f["samples_per_s"] = Number(r.samples_per_s);
  f["create_s"] = Number(r.create_s);
  f["server_cpu_us_per_sample"] = Number(r.server_cpu_us_per_sample);
  f["client_cpu_us_per_sample"] = Number(r.client_cpu_us_per_sample);
  f["errors"] = Number(r.errors);
  f["first_error"] = Text(r.first_error);
  f["rejected_batches"] = Number(static_cast<double>(r.rejected));
  f["streams_with_output_mismatch"] = Number(static_cast<double>(r.output_mismatch));
  f["rss_before_bytes"] = Number(static_cast<double>(r.rss_before));
  f["rss_created_bytes"] = Number(static_cast<double>(r.rss_created));
  f["rss_end_bytes"] = Number(static_cast<double>(r.rss_end));
  if (r.sessions > 0 && r.rss_before > 0) {
    f["rss_per_session_created_bytes"] = Number(static_cast<double>(r.rss_created - r.rss_before) / r.sessions);
    f["rss_per_session_end_bytes"] = Number(static_cast<double>(r.rss_end - r.rss_before) / r.sessions);
  }
  if (r.mode == "paced") {
    f["rtt"] = PercentilesValue(r.rtt);
    f["client_send_lag"] = PercentilesValue(r.lag);
    f["alarm_latency_from_batch_send"] = PercentilesValue(r.alarm_send);
    f["alarm_latency_from_sample"] = PercentilesValue(r.alarm_sample);
    f["unacked_batches"] = Number(static_cast<double>(r.unacked));
    f["raised_events"] = Number(static_cast<double>(r.raised));
    f["held"] = Number(r.held ? 1 : 0);
  }
  return value;
}

// The median samples/s of a scenario's repeats against one server (NaN if none ran).
double MedianRate(const std::vector<CellResult>& results, const std::string& target, const std::string& mode,
                  int sessions, int batch) {
  std::vector<double> rates;
  for (const CellResult& r : results) {
    if (r.target == target && r.mode == mode && r.sessions == sessions && r.batch == batch) {
      rates.push_back(r.samples_per_s);
    }
  }
  if (rates.empty()) return NAN;
  std::sort(rates.begin(), rates.end());
  const size_t n = rates.size();
  return n % 2 == 1 ? rates[n / 2] : 0.5 * (rates[n / 2 - 1] + rates[n / 2]);
}

std::string Ratio(double a, double b) { return b > 0 && std::isfinite(a) ? absl::StrFormat("%.2f", a / b) : "-"; }
std::string Ms(double v) { return std::isnan(v) ? "-" : std::isinf(v) ? "inf" : absl::StrFormat("%.2f", v); }
std::string Mib(int64_t bytes) { return bytes < 0 ? "-" : absl::StrFormat("%.1f", bytes / 1048576.0); }

void PrintTable(const std::vector<CellResult>& results, const std::string& mode) {
  if (mode == "throughput") {
    std::printf("\n%-7s %-8s %16s %16s %16s %9s %9s %9s   (median of the repeats)\n", "batch", "sessions",
                "hotfire samp/s", "durable samp/s", "noop samp/s", "mem/noop", "dur/noop", "dur/mem");
    std::vector<std::pair<int, int>> keys;
    for (const CellResult& r : results) {
      if (std::find(keys.begin(), keys.end(), std::make_pair(r.batch, r.sessions)) == keys.end()) {
        keys.emplace_back(r.batch, r.sessions);
      }
    }
    for (auto [batch, sessions] : keys) {
      const double h = MedianRate(results, "hotfire", mode, sessions, batch);
      const double d = MedianRate(results, "durable", mode, sessions, batch);
      const double n = MedianRate(results, "noop", mode, sessions, batch);
      std::printf("%-7d %-8d %16.0f %16.0f %16.0f %9s %9s %9s\n", batch, sessions, h, d, n, Ratio(h, n).c_str(),
                  Ratio(d, n).c_str(), Ratio(d, h).c_str());
    }
  } else if (mode == "paced") {
    std::printf("\n%-8s %-8s %9s %9s %9s %9s %11s %8s %10s %10s %9s %5s\n", "target", "sessions", "p50 ms", "p99 ms",
                "max ms", "lag p99", "samples/s", "unacked", "alarm p50", "alarm p99", "alarms", "held");
    for (const CellResult& r : results) {
      std::printf("%-8s %-8d %9s %9s %9s %9s %11.0f %8lld %10s %10s %9lld %5s\n", r.target.c_str(), r.sessions,
                  Ms(r.rtt.p50_ms).c_str(), Ms(r.rtt.p99_ms).c_str(), Ms(r.rtt.max_ms).c_str(),
                  Ms(r.lag.p99_ms).c_str(), r.samples_per_s, static_cast<long long>(r.unacked),
                  Ms(r.alarm_send.p50_ms).c_str(), Ms(r.alarm_send.p99_ms).c_str(),
                  static_cast<long long>(r.alarm_send.count), r.held ? "yes" : "NO");
    }
    std::printf("(alarm: RAISED receipt minus the send of the batch carrying decided_sequence)\n");
    for (const CellResult& r : results) {
      if (r.alarm_sample.count > 0) {
        std::printf("%s %d sessions: alarm from the deciding sample's acquisition p50 %s ms, p99 %s ms\n",
                    r.target.c_str(), r.sessions, Ms(r.alarm_sample.p50_ms).c_str(), Ms(r.alarm_sample.p99_ms).c_str());
      }
    }
  }
  std::printf("\n%-8s %-10s %-8s %-6s %10s %10s %10s %14s %14s %9s %s\n", "target", "mode", "sessions", "batch",
              "RSS0 MiB", "RSScr MiB", "RSSend MiB", "B/session cr", "B/session end", "create s", "errors");
  for (const CellResult& r : results) {
    const double per_created = r.rss_before > 0 ? static_cast<double>(r.rss_created - r.rss_before) / r.sessions : NAN;
    const double per_end = r.rss_before > 0 ? static_cast<double>(r.rss_end - r.rss_before) / r.sessions : NAN;
    std::printf("%-8s %-10s %-8d %-6d %10s %10s %10s %14.0f %14.0f %9.2f %d %s\n", r.target.c_str(), r.mode.c_str(),
                r.sessions, r.batch, Mib(r.rss_before).c_str(), Mib(r.rss_created).c_str(), Mib(r.rss_end).c_str(),
                per_created, per_end, r.create_s, r.errors, r.first_error.c_str());
  }
}

int WriteWorkload(const Workload& workload) {
  const std::string path = absl::GetFlag(FLAGS_write_workload_csv);
  const int64_t n = absl::GetFlag(FLAGS_workload_samples);
  const double rate = absl::GetFlag(FLAGS_rate_hz);
  PulseFault fault;
  fault.period = static_cast<int64_t>(absl::GetFlag(FLAGS_fault_period_s) * rate);
  fault.on = static_cast<int64_t>(absl::GetFlag(FLAGS_fault_on_s) * rate);
  fault.start = static_cast<int64_t>(absl::GetFlag(FLAGS_fault_start_s) * rate);  // session 0's
  fault.offset_pa = absl::GetFlag(FLAGS_fault_offset_pa);
  v1::SampleBatch batch;
  workload.Fill(0, static_cast<int>(n), fault, &batch);
  Recording recording;
  recording.time_ns.assign(batch.t_ns().begin(), batch.t_ns().end());
  for (const v1::Column& column : batch.columns()) {
    recording.channel_names.push_back(column.channel());
    recording.columns.emplace_back(column.values().begin(), column.values().end());
  }
  if (absl::Status s = formats::WriteRecordingCsv(recording, path); !s.ok()) {
    std::fprintf(stderr, "hotfire_loadgen: %s\n", std::string(s.message()).c_str());
    return 1;
  }
  std::string json;
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = true;
  options.preserve_proto_field_names = true;
  v1::RunConfig config = workload.config();
  config.set_run_id("loadgen_workload");
  (void)google::protobuf::util::MessageToJsonString(config, &json, options);
  std::ofstream(path + ".json") << json;
  std::printf("wrote %s (%lld samples, pulses of %+.0f Pa on p_out from sample %lld every %lld for %lld) and %s.json\n",
              path.c_str(), static_cast<long long>(n), fault.offset_pa, static_cast<long long>(fault.start),
              static_cast<long long>(fault.period), static_cast<long long>(fault.on), path.c_str());
  return 0;
}

void OnSignal(int sig) {
  KillAllChildren();
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

int Main() {
  absl::StatusOr<Workload> workload =
      Workload::Load(absl::GetFlag(FLAGS_recording), absl::GetFlag(FLAGS_config), absl::GetFlag(FLAGS_steady_from_s),
                     absl::GetFlag(FLAGS_steady_to_s));
  if (!workload.ok()) {
    std::fprintf(stderr, "hotfire_loadgen: %s\n", std::string(workload.status().message()).c_str());
    return 2;
  }
  if (!absl::GetFlag(FLAGS_write_workload_csv).empty()) return WriteWorkload(*workload);

  const std::string mode = absl::GetFlag(FLAGS_mode);
  if (mode != "throughput" && mode != "paced" && mode != "memory") {
    std::fprintf(stderr, "hotfire_loadgen: --mode must be throughput, paced or memory, got '%s'\n", mode.c_str());
    return 2;
  }
  std::vector<int> sessions = ParseList(absl::GetFlag(FLAGS_sessions), "sessions");
  const std::vector<int> batches = ParseList(absl::GetFlag(FLAGS_batch), "batch");
  const bool sweep = mode == "paced" && absl::GetFlag(FLAGS_sweep);
  if (sweep) sessions = ParseList(absl::GetFlag(FLAGS_sweep_sessions), "sweep_sessions");
  std::vector<std::string> names;
  for (absl::string_view t : absl::StrSplit(absl::GetFlag(FLAGS_targets), ',', absl::SkipEmpty())) {
    if (t != "noop" && t != "hotfire" && t != "durable") {
      std::fprintf(stderr, "hotfire_loadgen: --targets: unknown '%s' (noop, hotfire, durable)\n",
                   std::string(t).c_str());
      return 2;
    }
    names.emplace_back(t);
  }
  const int max_sessions = *std::max_element(sessions.begin(), sessions.end());

  // Thousands of connections: two descriptors per session here, one in the server.
  rlimit files;
  if (::getrlimit(RLIMIT_NOFILE, &files) == 0) {
    files.rlim_cur = files.rlim_max;
    ::setrlimit(RLIMIT_NOFILE, &files);
  }
  std::string work_dir = absl::GetFlag(FLAGS_work_dir);
  bool remove_work_dir = false;
  if (work_dir.empty()) {
    char pattern[] = "/tmp/hotfire_loadgen.XXXXXX";
    if (::mkdtemp(pattern) == nullptr) {
      std::fprintf(stderr, "hotfire_loadgen: cannot create a temporary directory\n");
      return 1;
    }
    work_dir = pattern;
    remove_work_dir = true;
  } else if (::mkdir(work_dir.c_str(), 0755) != 0 && errno != EEXIST) {
    std::fprintf(stderr, "hotfire_loadgen: cannot create --work_dir %s\n", work_dir.c_str());
    return 1;
  }
  ::signal(SIGINT, OnSignal);
  ::signal(SIGTERM, OnSignal);
  ::signal(SIGPIPE, SIG_IGN);

  std::vector<CellResult> results;
  int exit_code = 0;
  {
    Runner runner(&*workload, work_dir);
    const int tenants = std::max(absl::GetFlag(FLAGS_tenants), max_sessions);
    if (absl::Status s = runner.StartServers(names, tenants); !s.ok()) {
      std::fprintf(stderr, "hotfire_loadgen: %s\n", std::string(s.message()).c_str());
      return 1;
    }
    std::printf("workload: %d detectors (%s, %s), %d channels, %lld looped samples; work dir %s\n",
                workload->config().detectors_size(), workload->config().detectors(0).name().c_str(),
                workload->config().detectors(1).name().c_str(), workload->config().channels_size(),
                static_cast<long long>(workload->loop_samples()), work_dir.c_str());
    std::fflush(stdout);
    auto report = [&](const CellResult& r) {
      std::printf("  %-7s %-10s sessions=%-5d batch=%-5d tenants=%-4d samples/s=%-10.0f", r.target.c_str(),
                  r.mode.c_str(), r.sessions, r.batch, r.tenants, r.samples_per_s);
      if (r.mode == "paced") {
        std::printf(" p50=%sms p99=%sms max=%sms lag_p99=%sms unacked=%lld alarms=%lld %s", Ms(r.rtt.p50_ms).c_str(),
                    Ms(r.rtt.p99_ms).c_str(), Ms(r.rtt.max_ms).c_str(), Ms(r.lag.p99_ms).c_str(),
                    static_cast<long long>(r.unacked), static_cast<long long>(r.alarm_send.count),
                    r.held ? "held" : "NOT HELD");
      }
      std::printf(" cpu_us/sample server=%.3f client=%.3f", r.server_cpu_us_per_sample, r.client_cpu_us_per_sample);
      if (r.rss_before > 0) {
        std::printf(" rss=%s->%s->%s MiB", Mib(r.rss_before).c_str(), Mib(r.rss_created).c_str(), Mib(r.rss_end).c_str());
      }
      if (r.errors > 0) std::printf(" errors=%d (%s)", r.errors, r.first_error.c_str());
      std::printf("\n");
      std::fflush(stdout);
    };

    std::map<std::string, int> largest_held;
    std::map<std::string, bool> failed;
    if (mode == "throughput") {
      // Repeats alternate which server goes first, so that a slow spell of the shared machine
      // does not always fall on the same one.
      const int repeats = std::max(1, absl::GetFlag(FLAGS_repeat));
      for (int batch : batches) {
        for (int n : sessions) {
          for (int k = 0; k < repeats; ++k) {
            for (size_t j = 0; j < runner.targets().size(); ++j) {
              Target& target = runner.targets()[k % 2 == 0 ? j : runner.targets().size() - 1 - j];
              results.push_back(runner.Run(target, mode, n, batch, 0));
              results.back().repeat = k;
              report(results.back());
            }
          }
        }
      }
    } else if (mode == "memory") {
      for (int n : sessions) {
        for (Target& target : runner.targets()) {
          results.push_back(runner.Run(target, mode, n, 1000, absl::GetFlag(FLAGS_memory_samples)));
          report(results.back());
        }
      }
    } else {
      for (int n : sessions) {
        for (Target& target : runner.targets()) {
          if (failed[target.name]) continue;
          results.push_back(runner.Run(target, mode, n, batches[0], 0));
          report(results.back());
          if (sweep) {
            if (results.back().held) {
              largest_held[target.name] = n;
            } else {
              failed[target.name] = true;
            }
          }
        }
        if (sweep && std::all_of(names.begin(), names.end(), [&](const std::string& t) { return failed[t]; })) break;
      }
    }
    for (const CellResult& r : results) exit_code |= r.errors > 0 ? 1 : 0;
    PrintTable(results, mode);
    if (sweep) {
      std::printf("\nlargest session count held at p99 <= %g ms (batches of %d at %g Hz):\n",
                  absl::GetFlag(FLAGS_p99_limit_ms), batches[0], absl::GetFlag(FLAGS_rate_hz));
      for (const std::string& t : names) {
        std::printf("  %-8s %s%s\n", t.c_str(), largest_held.count(t) ? absl::StrCat(largest_held[t]).c_str() : "none",
                    failed[t] ? "" : " (every count tried held)");
      }
    }

    if (const std::string path = absl::GetFlag(FLAGS_json); !path.empty()) {
      google::protobuf::Struct root;
      auto& f = *root.mutable_fields();
      f["mode"] = Text(mode);
      f["seconds"] = Number(absl::GetFlag(FLAGS_seconds));
      f["warmup_s"] = Number(absl::GetFlag(FLAGS_warmup_s));
      f["window"] = Number(absl::GetFlag(FLAGS_window));
      f["repeat"] = Number(absl::GetFlag(FLAGS_repeat));
      if (mode == "throughput") {
        auto& medians = *f["throughput_medians"].mutable_list_value();
        for (int batch : batches) {
          for (int n : sessions) {
            google::protobuf::Value m;
            auto& mf = *m.mutable_struct_value()->mutable_fields();
            mf["batch"] = Number(batch);
            mf["sessions"] = Number(n);
            const double h = MedianRate(results, "hotfire", mode, n, batch);
            const double o = MedianRate(results, "noop", mode, n, batch);
            const double d = MedianRate(results, "durable", mode, n, batch);
            mf["durable_samples_per_s"] = Number(d);
            mf["durable_ratio_to_noop"] = Number(o > 0 ? d / o : NAN);
            mf["durable_ratio_to_memory"] = Number(h > 0 ? d / h : NAN);
            mf["hotfire_samples_per_s"] = Number(h);
            mf["noop_samples_per_s"] = Number(o);
            mf["ratio"] = Number(o > 0 ? h / o : NAN);
            *medians.add_values() = m;
          }
        }
      }
      f["rate_hz"] = Number(absl::GetFlag(FLAGS_rate_hz));
      f["detectors"] = Text(absl::StrCat(workload->config().detectors(0).name(), ",",
                                         workload->config().detectors(1).name()));
      f["p99_limit_ms"] = Number(absl::GetFlag(FLAGS_p99_limit_ms));
      f["hardware_concurrency"] = Number(std::thread::hardware_concurrency());
      for (const std::string& t : names) {
        if (sweep) f[absl::StrCat("largest_held_sessions_", t)] = Number(largest_held.count(t) ? largest_held[t] : 0);
      }
      auto& cells = *f["cells"].mutable_list_value();
      for (const CellResult& r : results) *cells.add_values() = CellValue(r);
      std::string json;
      google::protobuf::util::JsonPrintOptions options;
      options.add_whitespace = true;
      (void)google::protobuf::util::MessageToJsonString(root, &json, options);
      std::ofstream(path) << json;
      std::printf("\nfigures written to %s\n", path.c_str());
    }
    for (Target& target : runner.targets()) {
      const int status = target.process->Stop(absl::Seconds(15));
      if (status != 0) {
        std::fprintf(stderr, "hotfire_loadgen: %s exited with %d; its log: %s/%s.log\n", target.name.c_str(), status,
                     work_dir.c_str(), target.name.c_str());
        remove_work_dir = false;
      }
    }
  }
  if (exit_code != 0) remove_work_dir = false;
  if (remove_work_dir) {
    for (const char* file : {"tenants.json", "hotfire.log", "noop.log", "hotfire.port", "noop.port"}) {
      ::unlink(absl::StrCat(work_dir, "/", file).c_str());
    }
    ::rmdir(work_dir.c_str());
  } else {
    std::printf("server logs kept in %s\n", work_dir.c_str());
  }
  return exit_code;
}

}  // namespace
}  // namespace hotfire::bench

int main(int argc, char** argv) {
  absl::SetProgramUsageMessage(
      "hotfire_loadgen --mode=throughput|paced|memory [--sessions=N,...] [--batch=B,...] [--seconds=T] [--sweep] "
      "[--json=FILE]\nStarts hotfired and hotfire_noop_server on loopback and measures Hotfire against the "
      "transport's ceiling.");
  absl::ParseCommandLine(argc, argv);
  // Debian builds Abseil without NDEBUG, so every Mutex::Lock also runs the deadlock detector
  // (GraphCycles) unless it is switched off.
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);
  return hotfire::bench::Main();
}
