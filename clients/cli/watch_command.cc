// hotfire watch --session ID: follows a live session in the terminal (WatchSession, a viewer's
// call): every flag and state change and every alarm event as it comes, and a line of the
// detectors' latest residual and delta envelopes at most every --status_s. Ends when the session
// closes, the server drops the watch, or on Ctrl-C.
#include <pthread.h>
#include <signal.h>

#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "client_flags.h"
#include "command_line.h"
#include "commands.h"
#include "hotfire/client/session_client.h"
#include "hotfire/client/state_names.h"
#include "session_printing.h"

namespace hotfire::cli {
namespace {

int Fail(const std::string& message, int code) {
  std::fprintf(stderr, "hotfire watch: %s\n", message.c_str());
  return code;
}

std::string FlagText(uint32_t flags, const v1::DetectorInfo* info) {
  std::vector<std::string> up;
  if (flags & v1::FLAG_BIT_S1) up.push_back(info ? info->s1_flag() : "s1");
  if (flags & v1::FLAG_BIT_S2) up.push_back(info ? info->s2_flag() : "s2");
  if (up.empty()) return "no flag";
  std::string text;
  for (const std::string& u : up) absl::StrAppend(&text, text.empty() ? "" : " + ", u);
  return text;
}


// Prints what a watch delivers. Single-threaded (the watch's thread).
class WatchPrinter {
 public:
  explicit WatchPrinter(absl::Duration status_every) : status_every_(status_every) {}

  bool On(const v1::WatchResponse& r) {
    switch (r.message_case()) {
      case v1::WatchResponse::kSession: {
        const bool first = !have_session_;
        session_ = r.session();
        have_session_ = true;
        if (first) {
          std::printf("watching session %s (run %s, %s): %d detectors, %lld samples so far, %d alarms open\n",
                      session_.session_id().c_str(), session_.run_id().c_str(),
                      SessionStateName(session_.state()).c_str(), session_.detectors_size(),
                      static_cast<long long>(session_.counts().samples_processed()), session_.open_alarms());
          last_flags_.assign(session_.detectors_size(), 0);
          last_state_.assign(session_.detectors_size(), -1);
        } else {
          std::printf("session %s is now %s\n", session_.session_id().c_str(), SessionStateName(session_.state()).c_str());
        }
        break;
      }
      case v1::WatchResponse::kChanges:
        for (const v1::DetectorChange& c : r.changes().changes()) PrintChange(c);
        break;
      case v1::WatchResponse::kEvent:
        std::printf("%s\n", EventLine(r.event(), t0()).c_str());
        break;
      case v1::WatchResponse::kOutputs:
        MaybePrintStatus(r.outputs());
        break;
      case v1::WatchResponse::kNotice:
        std::printf("notice: %s%s%s\n", v1::WatchNotice::Kind_Name(r.notice().kind()).c_str(),
                    r.notice().message().empty() ? "" : ": ", r.notice().message().c_str());
        break;
      default:
        break;  // a newer server's message
    }
    std::fflush(stdout);
    return true;
  }

 private:
  int64_t t0() const { return session_.record().t0_ns(); }
  const v1::DetectorInfo* Info(int d) const {
    return d >= 0 && d < session_.detectors_size() ? &session_.detectors(d) : nullptr;
  }

  void PrintChange(const v1::DetectorChange& c) {
    const v1::DetectorInfo* info = Info(c.detector());
    const std::string name = info ? info->name() : absl::StrCat("detector ", c.detector());
    const size_t d = static_cast<size_t>(c.detector());
    if (d >= last_flags_.size()) {
      last_flags_.resize(d + 1, 0);
      last_state_.resize(d + 1, -1);
    }
    const uint32_t flag_bits = c.flags() & (v1::FLAG_BIT_S1 | v1::FLAG_BIT_S2);
    if (flag_bits != last_flags_[d]) {
      std::printf("[%s] %-20s flags: %s\n", RelativeSeconds(c.t_ns(), t0()).c_str(), name.c_str(),
                  FlagText(flag_bits, info).c_str());
      last_flags_[d] = flag_bits;
    }
    if (static_cast<int>(c.state()) != last_state_[d]) {
      std::printf("[%s] %-20s state: %s\n", RelativeSeconds(c.t_ns(), t0()).c_str(), name.c_str(),
                  client::DetectorStateName(c.state()).c_str());
      last_state_[d] = c.state();
    }
  }

  void MaybePrintStatus(const v1::DecimatedOutputs& outputs) {
    if (status_every_ <= absl::ZeroDuration() || outputs.t_end_ns_size() == 0) return;
    const absl::Time now = absl::Now();
    if (now - last_status_ < status_every_) return;
    last_status_ = now;
    const int last = outputs.t_end_ns_size() - 1;
    std::string line = absl::StrCat("[", RelativeSeconds(outputs.t_end_ns(last), t0()), "]");
    for (int d = 0; d < outputs.detectors_size(); ++d) {
      const v1::DecimatedDetector& det = outputs.detectors(d);
      const v1::DetectorInfo* info = Info(d);
      if (det.residual().min_size() <= last || det.delta().max_size() <= last) continue;
      absl::StrAppend(&line, " ", info ? info->name() : absl::StrCat(d), " r[",
                      absl::StrFormat("%.4g,%.4g", det.residual().min(last), det.residual().max(last)), "] delta ",
                      absl::StrFormat("%.4g", det.delta().max(last)));
    }
    std::printf("%s\n", line.c_str());
  }

  const absl::Duration status_every_;
  v1::Session session_;
  bool have_session_ = false;
  std::vector<uint32_t> last_flags_;
  std::vector<int> last_state_;
  absl::Time last_status_ = absl::InfinitePast();
};

}  // namespace

int WatchCommand(const std::vector<std::string>& args) {
  std::unique_ptr<CLI::App> app = NewCommandApp(
      "hotfire watch",
      "Follows a live session on hotfired: every flag and state change and every alarm event as it comes, and a "
      "status line of the detectors' envelopes. Ends when the session closes, the server drops the watch, or on "
      "Ctrl-C. The session is --session or the first argument.");
  std::string session_flag, session_arg;
  double rate = 2, history = 0, status_s = 5;
  ConnectionFlags connection_flags;
  app->add_option("--session", session_flag, "session id (from `hotfire sessions list` or replay's output)");
  app->add_option("session", session_arg, "the session id, if not given as --session");
  app->add_option("--rate", rate, "points per second of sample time per series the server sends (min/max kept)");
  app->add_option("--history_s", history, "start this many seconds of sample time back (within the server's buffer)");
  app->add_option("--status_s", status_s, "seconds between status lines of the detectors' envelopes; 0: none");
  AddConnectionFlags(*app, &connection_flags, /*with_instance=*/true);
  if (std::optional<int> done = ParseCommandLine(*app, args)) return *done;
  if (!session_flag.empty() && !session_arg.empty()) {
    return UsageError(*app, absl::StrCat("unexpected argument '", session_arg, "' (--session is given)"));
  }
  const std::string session_id = session_flag.empty() ? session_arg : session_flag;
  if (session_id.empty()) return UsageError(*app, "--session is required");
  if (!(rate >= 0)) return Fail(absl::StrCat("--rate: must be >= 0, got ", rate), kExitUsage);
  if (!(history >= 0)) return Fail(absl::StrCat("--history_s: must be >= 0, got ", history), kExitUsage);
  if (!(status_s >= 0)) return Fail(absl::StrCat("--status_s: must be >= 0, got ", status_s), kExitUsage);

  // Ctrl-C cancels the watch: the signals are taken by a thread of ours (sigwait), so they are
  // blocked here, before gRPC starts threads that would inherit another mask.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGUSR1);  // ours: the watch ended, the signal thread may go
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  client::WatchCanceller canceller;
  std::thread signal_thread([&signals, &canceller] {
    int signal = 0;
    if (sigwait(&signals, &signal) == 0 && signal != SIGUSR1) canceller.Cancel();
  });
  auto end_signal_thread = [&signal_thread] {
    pthread_kill(signal_thread.native_handle(), SIGUSR1);
    signal_thread.join();
  };

  absl::StatusOr<client::ConnectionOptions> connection = ConnectionOptionsFromFlags(connection_flags);
  if (!connection.ok()) {
    end_signal_thread();
    return Fail(std::string(connection.status().message()),
                connection.status().code() == absl::StatusCode::kInvalidArgument ? kExitUsage : kExitError);
  }
  absl::StatusOr<client::SessionClient> client = client::SessionClient::Connect(*connection);
  if (!client.ok()) {
    end_signal_thread();
    return Fail(std::string(client.status().message()), kExitUsage);
  }
  v1::WatchRequest request;
  request.set_session_id(session_id);
  request.set_max_points_per_second(rate);
  request.set_history_s(history);
  WatchPrinter printer(absl::Seconds(status_s));
  const absl::Status status =
      client->Watch(request, [&printer](const v1::WatchResponse& r) { return printer.On(r); }, &canceller);
  const bool interrupted = canceller.cancelled();
  end_signal_thread();
  if (interrupted) return kExitOk;
  if (!status.ok()) return Fail(DescribeError(status, absl::StrCat("WatchSession ", session_id), connection->target), ExitCodeFor(status));
  return kExitOk;
}

}  // namespace hotfire::cli
