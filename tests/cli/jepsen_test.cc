// Durability under fire, Jepsen-style (docs/durability.md): 20 `hotfire replay` runs stream the
// reference run at the same time into one hotfired with --data_dir while the test kills it with
// SIGKILL at 30 random moments and starts it again on the same directory and port. Meanwhile
// an operator acknowledges the alarms as they come, through AcknowledgeAlarm.
//
// What must hold, for every run: it completes (exit 0) in its one session; outputs.csv and
// episodes.csv are `hotfire detect`'s byte for byte (so no sample was lost, doubled or processed
// out of order); every alarm event reached the client exactly once (no event id printed twice);
// and every acknowledgement the server answered OK is in the run's exported record with who
// made it.
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "hotfire/client/connection.h"
#include "hotfire/client/session_client.h"
#include "support/command_result.h"
#include "support/example_tokens.h"
#include "support/loopback_hotfired.h"

namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using hotfire::testing::ReadFile;

const std::string kCli = HOTFIRE_CLI_PATH;
const std::string kSource = HOTFIRE_SOURCE_DIR;
const std::string kRecording = kSource + "/tests/data/reference_run/recording.csv";
const std::string kConfig = kSource + "/configs/reference_run.json";

constexpr int kRuns = 20;
constexpr int kKills = 30;

// The session id a replay printed on stderr ("session s-<8 hex>-<16 hex> for run ..."), once it
// has. (No std::regex: GCC 12 warns falsely inside it under the sanitizer build's -O2.)
std::string SessionIdIn(const std::string& err) {
  constexpr size_t kIdLength = 2 + 8 + 1 + 16;
  for (size_t at = err.find("session s-"); at != std::string::npos; at = err.find("session s-", at + 1)) {
    const std::string id = err.substr(at + 8, kIdLength);
    if (id.size() == kIdLength && err.compare(at + 8 + kIdLength, 9, " for run ") == 0) return id;
  }
  return "";
}

// The event ids a replay printed, one per alarm event line ("... event 7" at the line's end).
std::vector<uint64_t> EventIdsIn(const std::string& out) {
  std::vector<uint64_t> ids;
  std::istringstream lines(out);
  for (std::string line; std::getline(lines, line);) {
    const size_t at = line.rfind(" event ");
    if (at == std::string::npos) continue;
    const std::string digits = line.substr(at + 7);
    if (!digits.empty() && digits.find_first_not_of("0123456789") == std::string::npos) {
      ids.push_back(std::stoull(digits));
    }
  }
  return ids;
}

TEST(JepsenTest, TwentyRunsSurviveThirtySigkillsWithEveryFileAlarmAndAcknowledgementIntact) {
  const fs::path dir = fs::temp_directory_path() / ("hotfire_jepsen_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "data");
  const std::string token = hotfire::testing::ExampleToken("demo", "writer");
  ASSERT_FALSE(token.empty());
  const std::string detect = kCli + " detect --quiet --recording " + kRecording + " --config " + kConfig +
                             " --out_dir " + (dir / "detect").string() + " >/dev/null 2>&1";
  ASSERT_EQ(std::system(detect.c_str()), 0);

  const std::vector<std::string> durable = {"--data_dir=" + (dir / "data").string(), "--instance_name=jepsen"};
  auto life = std::make_unique<hotfire::testing::LoopbackHotfired>(dir, "life0", 0, durable);
  ASSERT_GT(life->port(), 0) << life->log();
  const int port = life->port();
  const std::string server = "127.0.0.1:" + std::to_string(port);

  // The runs: real time x3 (20 s of stream each), so that the kills land inside them.
  std::vector<hotfire::testing::CommandResult> results(kRuns);
  std::vector<std::thread> replays;
  for (int i = 0; i < kRuns; ++i) {
    fs::create_directories(dir / absl::StrCat("run", i));
    replays.emplace_back([&, i] {
      const fs::path run = dir / absl::StrCat("run", i);
      results[i] = hotfire::testing::RunShell(
          absl::StrCat("HOTFIRE_TOKEN=", token, " ", kCli, " replay --speed 3 --progress never --batch_samples ",
                       100 + 50 * i, " --recording ", kRecording, " --config ", kConfig, " --run_id jepsen_", i,
                       " --out_dir ", (run / "out").string(), " --server ", server),
          run / "stdout.txt", run / "stderr.txt");
    });
  }

  // The operator: acknowledges every RAISED event it sees, and remembers those answered OK.
  std::atomic<bool> done{false};
  std::mutex acked_mu;
  std::map<std::string, std::set<uint64_t>> acked;  // session id -> RAISED event ids
  int ack_failures = 0;
  int export_failures = 0;
  std::string last_export_failure;
  std::thread operator_thread([&] {
    hotfire::client::ConnectionOptions options;
    options.target = server;
    options.token = token;
    options.call_timeout = absl::Seconds(5);
    absl::StatusOr<hotfire::client::SessionClient> client = hotfire::client::SessionClient::Connect(options);
    if (!client.ok()) return;
    while (!done.load()) {
      for (int i = 0; i < kRuns && !done.load(); ++i) {
        const std::string session = SessionIdIn(ReadFile(dir / absl::StrCat("run", i) / "stderr.txt"));
        if (session.empty()) continue;
        // Between kills the server is up for a second or less: ask the channel to connect now
        // rather than fail fast while its reconnect backoff runs (as the replay's retries do).
        if (!client->channel()->WaitForConnected(absl::ToChronoTime(absl::Now() + absl::Seconds(2)))) continue;
        absl::StatusOr<hotfire::v1::RunExport> bundle = client->ExportSession(session);
        if (!bundle.ok()) {  // during a kill
          std::lock_guard<std::mutex> lock(acked_mu);
          ++export_failures;
          last_export_failure = bundle.status().ToString();
          continue;
        }
        if (bundle->summary().session().state() != hotfire::v1::SESSION_STATE_OPEN) continue;
        std::set<uint64_t> already;
        for (const auto& e : bundle->summary().alarms()) {
          if (e.kind() == hotfire::v1::AlarmEvent::KIND_ACKNOWLEDGED) already.insert(e.episode_event_id());
        }
        for (const auto& e : bundle->summary().alarms()) {
          if (e.kind() != hotfire::v1::AlarmEvent::KIND_RAISED || already.count(e.id())) continue;
          hotfire::v1::Acknowledge ack;
          ack.set_event_id(e.id());
          ack.set_by("jepsen operator");
          ack.set_note(absl::StrCat("run ", i));
          absl::StatusOr<hotfire::v1::AlarmEvent> answer = client->AcknowledgeAlarm(session, ack);
          std::lock_guard<std::mutex> lock(acked_mu);
          if (answer.ok()) {
            acked[session].insert(e.id());
          } else {
            ++ack_failures;  // during a kill: not acknowledged, nothing to keep
          }
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  });

  // The kills: at random moments (fixed seed, so a failure can be replayed), each once the
  // server is up again and has had 0.2-1.0 s to take traffic.
  std::mt19937 random(20261222);
  std::uniform_int_distribution<int> pause_ms(200, 1000);
  std::string logs;
  for (int kill = 1; kill <= kKills; ++kill) {
    std::this_thread::sleep_for(std::chrono::milliseconds(pause_ms(random)));
    life->Kill();
    logs += life->log();
    life = std::make_unique<hotfire::testing::LoopbackHotfired>(dir, absl::StrCat("life", kill), port, durable);
    ASSERT_GT(life->port(), 0) << life->log();
  }
  for (std::thread& t : replays) t.join();
  done.store(true);
  operator_thread.join();
  logs += life->log();

  hotfire::client::ConnectionOptions options;
  options.target = server;
  options.token = token;
  absl::StatusOr<hotfire::client::SessionClient> client = hotfire::client::SessionClient::Connect(options);
  ASSERT_TRUE(client.ok()) << client.status();
  const std::string detect_outputs = ReadFile(dir / "detect" / "outputs.csv");
  const std::string detect_episodes = ReadFile(dir / "detect" / "episodes.csv");
  int acknowledgements_checked = 0;
  for (int i = 0; i < kRuns; ++i) {
    SCOPED_TRACE(absl::StrCat("run jepsen_", i));
    const fs::path run = dir / absl::StrCat("run", i);
    ASSERT_EQ(results[i].exit_code, 0) << results[i].err;
    EXPECT_THAT(results[i].out, HasSubstr("samples: 60000 processed"));
    EXPECT_TRUE(ReadFile(run / "out" / "outputs.csv") == detect_outputs) << "outputs.csv differs from detect's";
    EXPECT_EQ(ReadFile(run / "out" / "episodes.csv"), detect_episodes);
    const std::vector<uint64_t> ids = EventIdsIn(results[i].out);
    EXPECT_EQ(std::set<uint64_t>(ids.begin(), ids.end()).size(), ids.size()) << "an alarm event printed twice";
    EXPECT_FALSE(ids.empty());
    const std::string session = SessionIdIn(results[i].err);
    absl::StatusOr<hotfire::v1::RunExport> bundle = client->ExportSession(session);
    ASSERT_TRUE(bundle.ok()) << bundle.status();
    EXPECT_EQ(bundle->summary().session().state(), hotfire::v1::SESSION_STATE_CLOSED);
    std::set<uint64_t> recorded;
    for (const auto& e : bundle->summary().alarms()) {
      if (e.kind() == hotfire::v1::AlarmEvent::KIND_ACKNOWLEDGED && e.acknowledged_by() == "jepsen operator") {
        recorded.insert(e.episode_event_id());
      }
    }
    for (uint64_t raised : acked[session]) {
      EXPECT_TRUE(recorded.count(raised)) << "the acknowledgement of event " << raised << " was answered OK and lost";
      ++acknowledgements_checked;
    }
  }
  // Each run kept its one session through every kill (recovered, never started again as a new
  // one): replay names its session once and restarts nothing. (The server's session_created lines
  // cannot be counted: a kill between logging the create and answering it makes the client's
  // retry find the session instead.)
  int recovered = 0;
  for (size_t at = logs.find("\"event\":\"session_recovered\""); at != std::string::npos;
       at = logs.find("\"event\":\"session_recovered\"", at + 1)) {
    ++recovered;
  }
  for (int i = 0; i < kRuns; ++i) {
    const std::string& err = results[i].err;
    int named = 0;
    for (size_t at = err.find(" for run jepsen_"); at != std::string::npos; at = err.find(" for run jepsen_", at + 1)) {
      ++named;
    }
    EXPECT_EQ(named, 1) << "run jepsen_" << i << " had more than one session:\n" << err;
    EXPECT_THAT(err, ::testing::Not(HasSubstr("again from its recording")));
  }
  EXPECT_GT(recovered, kRuns) << "the kills hit no open run";
  EXPECT_GT(acknowledgements_checked, 0) << "the operator acknowledged nothing: the test checked no acknowledgement ("
                                         << export_failures << " exports failed, the last: " << last_export_failure
                                         << ")";
  std::printf("[ jepsen   ] %d kills, %d sessions recovered, %d acknowledgements kept, %d refused during kills\n",
              kKills, recovered, acknowledgements_checked, ack_failures);
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

}  // namespace
