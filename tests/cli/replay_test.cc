// End-to-end tests of `hotfire replay` and `hotfire sessions`: a real hotfired process on a
// loopback port (the example tenants of deploy/), the real `hotfire` program, the reference run.
// The replay's outputs.csv and episodes.csv must be `hotfire detect`'s byte for byte, at any
// batch size, and still after the connection is cut mid-run (a TCP proxy in this process that
// closes its connections after given byte counts).
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "support/command_result.h"
#include "support/loopback_hotfired.h"
#include "support/loopback_proxy.h"

namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

int CountOf(const std::string& text, const std::string& needle) {
  int count = 0;
  for (size_t at = text.find(needle); at != std::string::npos; at = text.find(needle, at + needle.size())) ++count;
  return count;
}

const std::string kCli = HOTFIRE_CLI_PATH;
const std::string kSource = HOTFIRE_SOURCE_DIR;
const std::string kRecording = kSource + "/tests/data/reference_run/recording.csv";
const std::string kConfig = kSource + "/configs/reference_run.json";
const std::string kTokens = kSource + "/deploy/tenants.example.tokens.txt";

// The hotfired of this build (CMake passes its path and builds it first).
std::string HotfiredPath() { return HOTFIRE_HOTFIRED_PATH; }

using hotfire::testing::ReadFile;

// `document` (JSON) read by Debian's Python, which runs `program` on it as `d`; its stdout.
std::string ReadJsonWithPython(const fs::path& dir, const std::string& document, const std::string& program) {
  std::ofstream(dir / "document.json") << document;
  std::ofstream(dir / "read.py") << "import json, sys\nd = json.load(open(sys.argv[1]))\n" << program << "\n";
  const hotfire::testing::CommandResult r =
      hotfire::testing::RunShell("/usr/bin/python3 " + (dir / "read.py").string() + " " + (dir / "document.json").string(),
                                 dir / "py_stdout.txt", dir / "py_stderr.txt");
  EXPECT_EQ(r.exit_code, 0) << r.err << "\n" << document;
  return r.out;
}

// The rows of a text table after its header line, words joined by one space, up to the first
// line that `stop` starts.
std::vector<std::string> TableRows(const std::string& text, const std::string& header, const std::string& stop) {
  std::vector<std::string> rows;
  std::istringstream lines(text);
  bool in_table = false;
  for (std::string line; std::getline(lines, line);) {
    std::istringstream words(line);
    std::string joined, w;
    while (words >> w) joined += (joined.empty() ? "" : " ") + w;
    if (in_table && (joined.empty() || joined.rfind(stop, 0) == 0)) break;
    if (in_table) rows.push_back(joined);
    if (joined == header) in_table = true;
  }
  return rows;
}

// The example tenants' demo writer token ("demo writer <token>" in the tokens file).
std::string TokenOf(const std::string& tenant, const std::string& role) {
  std::istringstream lines(ReadFile(kTokens));
  std::string t, r, token;
  while (lines >> t >> r >> token) {
    if (t == tenant && r == role) return token;
  }
  return "";
}

using Result = hotfire::testing::CommandResult;

using Hotfired = hotfire::testing::LoopbackHotfired;

// A proxy cutting its connections once the bytes carried from the server, counted over all
// connections, reach the next of `cut_after_bytes`: the gRPC stream breaks mid-run like a pulled
// cable with a reset.
class ByteCountCuts {
 public:
  explicit ByteCountCuts(std::vector<int64_t> cut_after_bytes) : cuts_(std::move(cut_after_bytes)) {}

  hotfire::testing::LoopbackProxy::RelayFactory Relays() {
    return [this](size_t) { return std::make_unique<Relay>(this); };
  }
  int cuts_done() const { return cuts_done_.load(); }

 private:
  class Relay final : public hotfire::testing::LoopbackProxy::Relay {
   public:
    explicit Relay(ByteCountCuts* owner) : owner_(owner) {}
    hotfire::testing::LoopbackProxy::Verdict OnBytes(bool from_server, const unsigned char*, size_t n) override {
      if (!from_server) return {n, false};
      const int64_t total = owner_->downstream_bytes_.fetch_add(static_cast<int64_t>(n)) + static_cast<int64_t>(n);
      const size_t next = static_cast<size_t>(owner_->cuts_done_.load());
      if (next < owner_->cuts_.size() && total >= owner_->cuts_[next]) {
        ++owner_->cuts_done_;
        return {n, true};
      }
      return {n, false};
    }

   private:
    ByteCountCuts* const owner_;
  };

  const std::vector<int64_t> cuts_;
  std::atomic<int64_t> downstream_bytes_{0};
  std::atomic<int> cuts_done_{0};
};

class ReplayTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    suite_dir_ = new fs::path(fs::temp_directory_path() / ("hotfire_replay_" + std::to_string(::getpid())));
    fs::remove_all(*suite_dir_);
    fs::create_directories(*suite_dir_);
    server_ = new Hotfired(*suite_dir_);
    // The reference: the offline tool on the same recording and configuration.
    const std::string command = kCli + " detect --quiet --recording " + kRecording + " --config " + kConfig +
                                " --out_dir " + (*suite_dir_ / "detect").string() + " >/dev/null 2>&1";
    detect_ok_ = std::system(command.c_str()) == 0;
  }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
    fs::remove_all(*suite_dir_);
    delete suite_dir_;
  }

  void SetUp() override {
    ASSERT_TRUE(fs::exists(HotfiredPath())) << "hotfired is not built at " << HotfiredPath();
    ASSERT_GT(server_->port(), 0) << "hotfired did not start:\n" << server_->log();
    ASSERT_TRUE(detect_ok_);
    token_ = TokenOf("demo", "writer");
    ASSERT_FALSE(token_.empty());
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ = *suite_dir_ / name;
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }

  // Runs `hotfire <args>` with the demo writer's token (or `token`) in the environment; its
  // output goes to <name>.stdout.txt / <name>.stderr.txt in the test's directory, so that
  // commands running at the same time keep theirs apart.
  Result Run(const std::string& args, const std::string& token = "", const std::string& name = "cmd") const {
    return hotfire::testing::RunShell("HOTFIRE_TOKEN=" + (token.empty() ? token_ : token) + " " + kCli + " " + args,
                                      dir_ / (name + ".stdout.txt"), dir_ / (name + ".stderr.txt"));
  }

  std::string Server(int port) const { return "--server 127.0.0.1:" + std::to_string(port); }
  std::string ReplayArgs(const std::string& run_id, int port, const std::string& out_dir, int batch) const {
    return "replay --speed 0 --progress never --recording " + kRecording + " --config " + kConfig + " --run_id " +
           run_id + " --batch_samples " + std::to_string(batch) + " --out_dir " + out_dir + " " + Server(port);
  }

  void ExpectSameFilesAsDetect(const fs::path& out) const {
    const std::string detect_outputs = ReadFile(*suite_dir_ / "detect" / "outputs.csv");
    const std::string replay_outputs = ReadFile(out / "outputs.csv");
    EXPECT_GT(detect_outputs.size(), 1'000'000u);
    EXPECT_EQ(replay_outputs.size(), detect_outputs.size());
    EXPECT_TRUE(replay_outputs == detect_outputs) << "outputs.csv differs from detect's";
    EXPECT_EQ(ReadFile(out / "episodes.csv"), ReadFile(*suite_dir_ / "detect" / "episodes.csv"));
  }

  static fs::path* suite_dir_;
  static Hotfired* server_;
  static bool detect_ok_;
  fs::path dir_;
  std::string token_;
};

fs::path* ReplayTest::suite_dir_ = nullptr;
Hotfired* ReplayTest::server_ = nullptr;
bool ReplayTest::detect_ok_ = false;

class ReplayBatchTest : public ReplayTest, public ::testing::WithParamInterface<int> {};

TEST_P(ReplayBatchTest, OutputsAndEpisodesAreDetectsByteForByte) {
  const int batch = GetParam();
  const std::string run_id = "batch_" + std::to_string(batch);
  const Result r = Run(ReplayArgs(run_id, server_->port(), (dir_ / "out").string(), batch));
  ASSERT_EQ(r.exit_code, 0) << r.err << "\nserver log:\n" << server_->log();
  ExpectSameFilesAsDetect(dir_ / "out");
  EXPECT_THAT(r.out, HasSubstr("samples: 60000 processed"));
  EXPECT_THAT(r.out, HasSubstr("0 rejected"));
  EXPECT_THAT(r.out, HasSubstr("closed"));
  EXPECT_THAT(r.out, HasSubstr("1 attaches, 0 reconnects"));
  EXPECT_EQ(r.err.find(token_), std::string::npos) << "the token must never be printed";
  EXPECT_EQ(r.out.find(token_), std::string::npos);
}

INSTANTIATE_TEST_SUITE_P(BatchSizes, ReplayBatchTest, ::testing::Values(7, 50, 1000, 10'000));

// Every detector kind at once (held RLS and EKF with capped sums and lambda from a false-alarm
// target, both multivariate methods, a redline and a 2-of-5 group over them), streamed through
// hotfired: the files are detect's, byte for byte.
TEST_F(ReplayTest, EveryDetectorKindGivesDetectsBytes) {
  const std::string config = kSource + "/tests/data/reference_run/every_kind.json";
  const fs::path expected = dir_ / "detect_every_kind";
  ASSERT_EQ(std::system((kCli + " detect --quiet --recording " + kRecording + " --config " + config + " --out_dir " +
                         expected.string() + " >/dev/null 2>&1")
                            .c_str()),
            0);
  const Result r = Run("replay --speed 0 --progress never --recording " + kRecording + " --config " + config +
                       " --run_id every_kind --batch_samples 50 --out_dir " + (dir_ / "out").string() + " " +
                       Server(server_->port()));
  ASSERT_EQ(r.exit_code, 0) << r.err << "\nserver log:\n" << server_->log();
  const std::string detect_outputs = ReadFile(expected / "outputs.csv");
  EXPECT_GT(detect_outputs.size(), 1'000'000u);
  EXPECT_TRUE(ReadFile(dir_ / "out" / "outputs.csv") == detect_outputs) << "outputs.csv differs from detect's";
  EXPECT_EQ(ReadFile(dir_ / "out" / "episodes.csv"), ReadFile(expected / "episodes.csv"));
  EXPECT_THAT(ReadFile(expected / "episodes.csv"), HasSubstr("alarm,s1,members_flagged,"));
}

// The connection is cut after these many bytes from the server: mid-run, several times.
class ReplayResumeTest : public ReplayTest, public ::testing::WithParamInterface<std::vector<int64_t>> {};

TEST_P(ReplayResumeTest, FilesAreStillDetectsAfterTheConnectionIsCutMidRun) {
  const std::vector<int64_t> cuts = GetParam();
  ByteCountCuts policy(cuts);
  hotfire::testing::LoopbackProxy proxy(server_->port(), policy.Relays());
  const std::string run_id = "resume_" + std::to_string(cuts.front());
  const Result r = Run(ReplayArgs(run_id, proxy.port(), (dir_ / "out").string(), 50));
  ASSERT_EQ(r.exit_code, 0) << r.err << "\nserver log:\n" << server_->log();
  EXPECT_EQ(policy.cuts_done(), static_cast<int>(cuts.size())) << "the proxy did not cut as often as asked";
  EXPECT_THAT(r.err, HasSubstr("reconnecting"));
  EXPECT_THAT(r.err, HasSubstr("stream resumed"));
  ExpectSameFilesAsDetect(dir_ / "out");
  // Every sample processed once: none skipped as a duplicate means nothing was sent twice that
  // the server had processed, and 60000 processed means nothing was lost.
  EXPECT_THAT(r.out, HasSubstr("samples: 60000 processed"));
  EXPECT_THAT(r.out, HasSubstr("0 duplicates skipped"));
  EXPECT_THAT(r.out, HasSubstr(std::to_string(cuts.size() + 1) + " attaches")) << r.out;
}

INSTANTIATE_TEST_SUITE_P(Cuts, ReplayResumeTest,
                         ::testing::Values(std::vector<int64_t>{200'000}, std::vector<int64_t>{1'000'000, 3'000'000},
                                           std::vector<int64_t>{500'000, 2'500'000, 6'000'000}));

// The instance holding the run dies mid-run and another life of it comes back on the same
// address: the stream's reconnect finds its session lost (not NOT_FOUND), and replay starts the
// run again from its recording on the new instance; the files are still detect's.
TEST_F(ReplayTest, ARunWhoseSessionIsLostWithItsServerStartsAgainFromTheRecording) {
  auto first = std::make_unique<Hotfired>(dir_, "first");
  ASSERT_GT(first->port(), 0) << first->log();
  const int port = first->port();
  Result r;
  // 60 s of recording at 6x: 10 s, long enough to kill the server well inside the run.
  std::thread replay([&] {
    r = Run("replay --speed 6 --progress never --recording " + kRecording + " --config " + kConfig +
            " --run_id lost_run --out_dir " + (dir_ / "out").string() + " " + Server(port));
  });
  // Once samples are flowing (the first batches acknowledged), kill it.
  for (int i = 0; i < 300 && first->log().find("stream_attached") == std::string::npos; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  std::this_thread::sleep_for(std::chrono::seconds(2));
  first->Kill();
  Hotfired second(dir_, "second", port);
  replay.join();
  ASSERT_GT(second.port(), 0) << second.log();
  ASSERT_EQ(r.exit_code, 0) << r.err << "\nsecond server log:\n" << second.log();
  EXPECT_THAT(r.err, HasSubstr("is lost"));
  EXPECT_THAT(r.err, HasSubstr("starting run 'lost_run' again from its recording as a new session (restart 1"));
  EXPECT_THAT(r.out, HasSubstr("run restarted 1 time from the recording"));
  EXPECT_THAT(r.out, HasSubstr("samples: 60000 processed"));
  ExpectSameFilesAsDetect(dir_ / "out");
  // The second life created the run's session anew, under its own boot id.
  EXPECT_THAT(second.log(), HasSubstr("\"event\":\"session_created\""));
  EXPECT_THAT(second.log(), HasSubstr("\"instance\":\"second\""));
}

// --data_dir: hotfired is killed (SIGKILL) twice in the middle of a replayed run and started
// again on the same directory and port; the run goes on in the same session (recovered from its
// log, resumed by the client as after a broken stream), and its files are still detect's.
TEST_F(ReplayTest, ARunSurvivesItsServerKilledTwiceWhenTheServerHasADataDir) {
  const fs::path data = dir_ / "data";
  fs::create_directories(data);
  const std::vector<std::string> durable = {"--data_dir=" + data.string(), "--instance_name=durable"};
  auto life = std::make_unique<Hotfired>(dir_, "life1", 0, durable);
  ASSERT_GT(life->port(), 0) << life->log();
  const int port = life->port();
  Result r;
  std::thread replay([&] {
    r = Run("replay --speed 6 --progress never --recording " + kRecording + " --config " + kConfig +
            " --run_id durable_run --out_dir " + (dir_ / "out").string() + " " + Server(port));
  });
  for (int i = 0; i < 300 && life->log().find("stream_attached") == std::string::npos; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  std::string logs;
  for (int kill = 2; kill <= 3; ++kill) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2500));
    life->Kill();
    logs += life->log();
    life = std::make_unique<Hotfired>(dir_, "life" + std::to_string(kill), port, durable);
    ASSERT_GT(life->port(), 0) << life->log();
    EXPECT_THAT(life->log(), HasSubstr("\"event\":\"session_recovered\""));
    EXPECT_THAT(life->log(), HasSubstr("\"run_id\":\"durable_run\""));
  }
  replay.join();
  logs += life->log();
  ASSERT_EQ(r.exit_code, 0) << r.err << "\nserver logs:\n" << logs;
  EXPECT_THAT(r.err, Not(HasSubstr("is lost")));
  EXPECT_THAT(r.out, Not(HasSubstr("restarted")));
  EXPECT_THAT(r.out, HasSubstr("samples: 60000 processed"));
  ExpectSameFilesAsDetect(dir_ / "out");
  // Created once, in the first life; recovered, not created, in the others.
  EXPECT_EQ(CountOf(logs, "\"event\":\"session_created\""), 1) << logs;
}

// A full disk under --data_dir: batches are refused in-band (REASON_NOT_DURABLE, not consumed),
// nothing is acknowledged that is not stored, and once space returns the run completes with
// detect's files. The file system is a small tmpfs made for the test (root only).
TEST_F(ReplayTest, AFullDataDirRefusesBatchesInBandAndTheRunCompletesOnceSpaceReturns) {
  const fs::path data = dir_ / "small";
  fs::create_directories(data);
  if (std::system(("mount -t tmpfs -o size=3m hotfire_test " + data.string() + " 2>/dev/null").c_str()) != 0) {
    GTEST_SKIP() << "cannot mount a tmpfs here (not root?)";
  }
  struct Unmount {
    fs::path dir;
    ~Unmount() { (void)std::system(("umount " + dir.string()).c_str()); }
  } unmount{data};
  // Leave about 1 MB: the run's log needs about 3.5 MB.
  ASSERT_EQ(std::system(("dd if=/dev/zero of=" + (data / "filler").string() +
                         " bs=1M count=2 status=none").c_str()),
            0);
  Hotfired server(dir_, "small_disk", 0, {"--data_dir=" + data.string()});
  ASSERT_GT(server.port(), 0) << server.log();
  Result r;
  std::thread replay([&] {
    r = Run("replay --speed 0 --progress never --batch_samples 500 --recording " + kRecording + " --config " +
            kConfig + " --run_id full_disk --out_dir " + (dir_ / "out").string() + " " + Server(server.port()));
  });
  // Refused, and health has gone NOT_SERVING (the housekeeping pass logs it): space returns.
  bool refused = false, failing = false;
  for (int i = 0; i < 600 && !(refused && failing); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    refused = ReadFile(dir_ / "cmd.stderr.txt").find("REASON_NOT_DURABLE") != std::string::npos;
    failing = server.log().find("\"event\":\"data_dir_failing\"") != std::string::npos;
  }
  EXPECT_TRUE(refused) << ReadFile(dir_ / "cmd.stderr.txt");
  EXPECT_TRUE(failing) << server.log();
  fs::remove(data / "filler");
  replay.join();
  ASSERT_EQ(r.exit_code, 0) << r.err << "\nserver log:\n" << server.log();
  EXPECT_THAT(r.err, HasSubstr("No space left on device"));
  EXPECT_THAT(r.err, Not(HasSubstr("its samples are lost")));
  EXPECT_THAT(r.out, HasSubstr("samples: 60000 processed"));
  ExpectSameFilesAsDetect(dir_ / "out");
  for (int i = 0; i < 50 && server.log().find("data_dir_writable_again") == std::string::npos; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the next housekeeping pass
  }
  EXPECT_THAT(server.log(), HasSubstr("\"event\":\"data_dir_writable_again\""));
}

TEST_F(ReplayTest, ADataDirThatIsMissingOrHeldByAnotherServerStopsTheStartWithTheReason) {
  const fs::path data = dir_ / "data";
  Hotfired missing(dir_, "missing", 0, {"--data_dir=" + data.string()});
  EXPECT_EQ(missing.port(), 0);
  EXPECT_THAT(missing.log(), HasSubstr(data.string()));
  EXPECT_THAT(missing.log(), HasSubstr("does not exist"));
  fs::create_directories(data);
  Hotfired holder(dir_, "holder", 0, {"--data_dir=" + data.string()});
  ASSERT_GT(holder.port(), 0) << holder.log();
  Hotfired second(dir_, "second", 0, {"--data_dir=" + data.string()});
  EXPECT_EQ(second.port(), 0);
  EXPECT_THAT(second.log(), HasSubstr("locked by another hotfired"));
  Hotfired bad_policy(dir_, "bad_policy", 0, {"--data_dir=" + data.string(), "--fsync=sometimes"});
  EXPECT_EQ(bad_policy.port(), 0);
  EXPECT_THAT(bad_policy.log(), HasSubstr("--fsync"));
}

// The run archive (docs/archive.md): a run closed in one life of hotfired, forgotten after
// --closed_retention_s and then killed (SIGKILL) with it, is still there in the next life: `sessions
// get`, `sessions list --archived` and `sessions export` answer from the archive, the exported
// configuration reproduces the run offline, and plain SQL on archive.sqlite3 counts its alarms.
TEST_F(ReplayTest, ARunClosedInAnEarlierLifeIsExportedFromTheArchiveAndSqlSeesItsAlarms) {
  const fs::path data = dir_ / "data";
  fs::create_directories(data);
  const std::vector<std::string> durable = {"--data_dir=" + data.string(), "--closed_retention_s=1"};
  auto life = std::make_unique<Hotfired>(dir_, "life1", 0, durable);
  ASSERT_GT(life->port(), 0) << life->log();
  const Result replay = Run(ReplayArgs("archived_run", life->port(), (dir_ / "live").string(), 1000));
  ASSERT_EQ(replay.exit_code, 0) << replay.err;
  const std::string marker = "session ";
  const size_t at = replay.err.find(marker);
  ASSERT_NE(at, std::string::npos) << replay.err;
  const std::string session_id =
      replay.err.substr(at + marker.size(), replay.err.find(' ', at + marker.size()) - at - marker.size());
  // Archived within a housekeeping pass (1 s), forgotten by the registry a retention later.
  for (int i = 0; i < 100 && life->log().find("\"event\":\"run_archived\"") == std::string::npos; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_THAT(life->log(), HasSubstr("\"event\":\"run_archived\""));
  std::this_thread::sleep_for(std::chrono::milliseconds(3000));
  life->Kill();
  EXPECT_FALSE(fs::exists(data / (session_id + ".log"))) << "the log of an archived, forgotten run is dropped";

  life = std::make_unique<Hotfired>(dir_, "life2", 0, durable);
  ASSERT_GT(life->port(), 0) << life->log();
  const std::string server = Server(life->port());
  const Result live_list = Run("sessions list --include_closed " + server);
  ASSERT_EQ(live_list.exit_code, 0) << live_list.err;
  EXPECT_THAT(live_list.out, Not(HasSubstr("archived_run")));
  const Result archived_list = Run("sessions list --archived --state closed " + server);
  ASSERT_EQ(archived_list.exit_code, 0) << archived_list.err;
  EXPECT_THAT(archived_list.out, HasSubstr(session_id));
  const Result get = Run("sessions get " + session_id + " " + server);
  ASSERT_EQ(get.exit_code, 0) << get.err;
  EXPECT_THAT(get.out, HasSubstr("state       closed (from the run archive)"));
  EXPECT_THAT(get.out, HasSubstr("60000 processed"));
  const Result exported =
      Run("sessions export --session " + session_id + " --out_dir " + (dir_ / "bundle").string() + " " + server);
  ASSERT_EQ(exported.exit_code, 0) << exported.err;
  const std::string detect = kCli + " detect --quiet --recording " + kRecording + " --config " +
                             (dir_ / "bundle" / "effective_config.json").string() + " --out_dir " +
                             (dir_ / "offline").string() + " >/dev/null 2>&1";
  ASSERT_EQ(std::system(detect.c_str()), 0);
  const std::string episodes = ReadFile(dir_ / "live" / "episodes.csv");
  EXPECT_EQ(ReadFile(dir_ / "offline" / "episodes.csv"), episodes);
  // One RAISED event per episode (episodes.csv: a header, then one line per episode).
  const int episode_count = CountOf(episodes, "\n") - 1;
  ASSERT_GT(episode_count, 0);
  const Result sql = hotfire::testing::RunShell(
      "sqlite3 " + (data / "archive.sqlite3").string() +
          " \"select count(*) from alarm_events where session_id = '" + session_id + "' and kind = 'RAISED'\"",
      dir_ / "sql.stdout.txt", dir_ / "sql.stderr.txt");
  ASSERT_EQ(sql.exit_code, 0) << sql.err;
  EXPECT_EQ(sql.out, std::to_string(episode_count) + "\n");
  // Another tenant's token does not see it: the answer is the one for an id of that earlier
  // life that never existed (session-lost: nothing says the run is there).
  const std::string never = session_id.substr(0, 11) + "0000000000000000";
  const Result other = Run("sessions get " + session_id + " " + server, TokenOf("mascotte", "viewer"));
  const Result made_up = Run("sessions get " + never + " " + server, TokenOf("mascotte", "viewer"));
  // Exit 5, "session lost" (docs/client.md): the server answered ABORTED with the reason, which
  // is neither "unreachable" (4) nor a take-over (3).
  EXPECT_EQ(other.exit_code, 5) << other.err;
  EXPECT_EQ(made_up.exit_code, 5) << made_up.err;
  EXPECT_THAT(other.err, HasSubstr("ABORTED"));
  EXPECT_THAT(other.err, HasSubstr("is lost"));
  const Result other_list = Run("sessions list --archived " + server, TokenOf("mascotte", "viewer"));
  ASSERT_EQ(other_list.exit_code, 0) << other_list.err;
  EXPECT_THAT(other_list.out, Not(HasSubstr(session_id)));
}

TEST_F(ReplayTest, ReplayingARunAlreadyStreamedIsRefusedWithTheSessionNamed) {
  Result first = Run(ReplayArgs("twice", server_->port(), (dir_ / "a").string(), 1000) + " --close=false");
  ASSERT_EQ(first.exit_code, 0) << first.err;
  EXPECT_THAT(first.out, HasSubstr("left open"));
  const Result second = Run(ReplayArgs("twice", server_->port(), (dir_ / "b").string(), 1000));
  EXPECT_EQ(second.exit_code, 1);
  EXPECT_THAT(second.err, HasSubstr("already has session"));
  EXPECT_THAT(second.err, HasSubstr("60000 samples streamed"));
  EXPECT_FALSE(fs::exists(dir_ / "b" / "outputs.csv"));
}

TEST_F(ReplayTest, SessionsListGetAndCloseShowTheRun) {
  ASSERT_EQ(Run(ReplayArgs("listed", server_->port(), (dir_ / "out").string(), 1000) + " --close=false").exit_code, 0);
  const Result list = Run("sessions list " + Server(server_->port()));
  ASSERT_EQ(list.exit_code, 0) << list.err;
  EXPECT_THAT(list.out, HasSubstr("listed"));
  // The session id is the first column of the row of run "listed".
  std::istringstream rows(list.out);
  std::string line, session_id;
  while (std::getline(rows, line)) {
    std::istringstream fields(line);
    std::string id, run;
    fields >> id >> run;
    if (run == "listed") session_id = id;
  }
  ASSERT_FALSE(session_id.empty()) << list.out;
  const Result get = Run("sessions get --session " + session_id + " " + Server(server_->port()));
  ASSERT_EQ(get.exit_code, 0) << get.err;
  EXPECT_THAT(get.out, HasSubstr("60000 processed"));
  EXPECT_THAT(get.out, HasSubstr("state       open"));
  EXPECT_THAT(get.out, HasSubstr("instance    hotfired\n")) << "the suite's server is --instance_name=hotfired";
  // --instance is sent as x-hotfire-instance, which only a proxy reads: directly, it changes
  // nothing.
  EXPECT_EQ(Run("sessions get --instance hotfired-9 --session " + session_id + " " + Server(server_->port())).exit_code,
            0);
  const Result json = Run("sessions get --format json " + session_id + " " + Server(server_->port()));
  ASSERT_EQ(json.exit_code, 0) << json.err;
  EXPECT_THAT(json.out, HasSubstr("\"run_id\": \"listed\""));
  // list --format json: one document whose sessions are the table's rows (id, run, state, samples).
  const Result list_json = Run("sessions list --format json " + Server(server_->port()));
  ASSERT_EQ(list_json.exit_code, 0) << list_json.err;
  const std::string from_json = ReadJsonWithPython(
      dir_, list_json.out,
      "for s in d['sessions']: print(s['session_id'], s['run_id'], s['state'].replace('SESSION_STATE_', '').lower(), "
      "int(s.get('counts', {}).get('samples_processed', 0)))");
  std::string from_table;
  std::istringstream table(list.out);
  std::getline(table, line);  // the header
  while (std::getline(table, line)) {
    std::istringstream fields(line);
    std::string id, run, state, samples;
    fields >> id >> run >> state >> samples;
    from_table += id + " " + run + " " + state + " " + samples + "\n";
  }
  EXPECT_EQ(from_json, from_table);
  EXPECT_THAT(from_json, HasSubstr(session_id + " listed open 60000\n"));
  const Result close = Run("sessions close --session " + session_id + " " + Server(server_->port()));
  ASSERT_EQ(close.exit_code, 0) << close.err;
  EXPECT_THAT(close.out, HasSubstr("closed"));
  EXPECT_THAT(close.out, HasSubstr("samples: 60000 processed"));
  const Result missing = Run("sessions get --session no-such-session " + Server(server_->port()));
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_THAT(missing.err, HasSubstr("NOT_FOUND"));
}

// replay --format json: stdout is one document (the alarm lines go to stderr) with the numbers
// the text summary prints for the same run.
TEST_F(ReplayTest, ReplayJsonIsOneDocumentWithTheTextSummarysNumbers) {
  const Result text = Run(ReplayArgs("json_text", server_->port(), (dir_ / "text").string(), 1000), "", "text");
  ASSERT_EQ(text.exit_code, 0) << text.err;
  const Result json =
      Run(ReplayArgs("json_doc", server_->port(), (dir_ / "json").string(), 1000) + " --format json", "", "json");
  ASSERT_EQ(json.exit_code, 0) << json.err;
  EXPECT_THAT(json.err, HasSubstr("RAISED"));  // the live alarm lines, off stdout
  const std::string read = ReadJsonWithPython(
      dir_, json.out,
      "for x in d['detectors']: print(x['detector'], x['episodes'])\n"
      "print('episodes', d['episodes'], 'closed', d['closed'])\n"
      "print('samples', d['samples_acknowledged'], int(d['summary']['session']['counts']['samples_processed']))");
  const std::vector<std::string> table = TableRows(text.out, "detector episodes", "stream:");
  ASSERT_FALSE(table.empty()) << text.out;
  std::string expected;
  for (const std::string& row : table) expected += row + "\n";
  const int episodes = CountOf(ReadFile(dir_ / "json" / "episodes.csv"), "\n") - 1;
  expected += "episodes " + std::to_string(episodes) + " closed True\nsamples 60000 60000\n";
  EXPECT_EQ(read, expected);
  EXPECT_EQ(ReadFile(dir_ / "json" / "episodes.csv"), ReadFile(dir_ / "text" / "episodes.csv"));
}

TEST_F(ReplayTest, AWrongTokenIsUnauthenticatedAndSaysWhatToCheck) {
  const fs::path out = dir_ / "stdout.txt", err = dir_ / "stderr.txt";
  const std::string command = "HOTFIRE_TOKEN=not-a-token " + kCli + " sessions list " + Server(server_->port()) + " >" +
                              out.string() + " 2>" + err.string();
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1);
  EXPECT_THAT(ReadFile(err), HasSubstr("UNAUTHENTICATED"));
  EXPECT_THAT(ReadFile(err), HasSubstr("check the token"));
  EXPECT_EQ(ReadFile(err).find("not-a-token"), std::string::npos) << "the token must never be printed";
}

TEST_F(ReplayTest, AnUnreachableServerIsTriedAgainForGiveUpSecondsThenExitsWithFour) {
  const Result r = Run(ReplayArgs("nowhere", 1, (dir_ / "out").string(), 50) + " --call_timeout_s 2 --give_up_s 1");
  EXPECT_EQ(r.exit_code, 4) << r.err;
  EXPECT_THAT(r.err, HasSubstr("UNAVAILABLE"));
  EXPECT_THAT(r.err, HasSubstr("replay: GetServerInfo on 127.0.0.1:1: UNAVAILABLE"));
  EXPECT_THAT(r.err, HasSubstr("trying again in 100ms"));
  EXPECT_FALSE(fs::exists(dir_ / "out" / "outputs.csv"));
}

// A server that is not up yet when the replay starts (or restarting under it): the first calls
// are retried like the stream, and the run completes as detect's once the server is there.
TEST_F(ReplayTest, ARunStartedBeforeItsServerWaitsForItAndCompletes) {
  int port = 0;
  {
    Hotfired probe(dir_, "probe");  // a port that was free a moment ago
    port = probe.port();
  }
  ASSERT_GT(port, 0);
  Result r;
  std::thread replay([&] { r = Run(ReplayArgs("late_server", port, (dir_ / "out").string(), 1000)); });
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  Hotfired late(dir_, "late", port);
  ASSERT_GT(late.port(), 0) << late.log();
  replay.join();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("replay: GetServerInfo on 127.0.0.1:" + std::to_string(port) + ": UNAVAILABLE"));
  ExpectSameFilesAsDetect(dir_ / "out");
}

TEST_F(ReplayTest, BadFlagsAreUsageErrorsNamingTheFlag) {
  Result r = Run(ReplayArgs("bad", server_->port(), (dir_ / "out").string(), 50) + " --mode sometimes");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--mode: every_sample or changes, got 'sometimes'"));
  r = Run(ReplayArgs("bad", server_->port(), (dir_ / "out").string(), 0));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--batch_samples: must be >= 1, got 0"));
  r = Run(ReplayArgs("bad", server_->port(), (dir_ / "out").string(), 50) + " --speed -2");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--speed: must be >= 0"));
  r = Run(ReplayArgs("bad", server_->port(), (dir_ / "out").string(), 20'000));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("exceeds the server's limit of 10000"));
  r = Run(ReplayArgs("bad", server_->port(), (dir_ / "out").string(), 50) + " --max_restarts 101");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--max_restarts: must be in [0, 100], got 101"));
  r = Run("sessions list --instance 'hotfired 1' " + Server(server_->port()));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--instance: 'hotfired 1' has a character outside [A-Za-z0-9_.-]"));
  r = Run("sessions list --state burning " + Server(server_->port()));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--state: open, closed, expired or abandoned, got 'burning'"));
  r = Run("sessions list --created_after 2026-13-01 " + Server(server_->port()));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--created_after: '2026-13-01' is not an RFC 3339 time"));
  r = Run("sessions list --limit -1 " + Server(server_->port()));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--limit: must be >= 0, got -1"));
  // The suite's server has no --data_dir: no archive to list, and it says so.
  r = Run("sessions list --archived " + Server(server_->port()));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("FAILED_PRECONDITION"));
  EXPECT_THAT(r.err, HasSubstr("--data_dir"));
}

TEST_F(ReplayTest, ChangesModeWritesDetectsEpisodesWithoutOutputs) {
  const Result r = Run(ReplayArgs("changes", server_->port(), (dir_ / "out").string(), 500) + " --mode changes");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "out" / "outputs.csv"));
  EXPECT_EQ(ReadFile(dir_ / "out" / "episodes.csv"), ReadFile(*suite_dir_ / "detect" / "episodes.csv"));
}

TEST_F(ReplayTest, TheExportedEffectiveConfigurationMakesDetectReproduceTheSession) {
  // Streamed with a live disarm/arm would need a scripted client; the reference run's own
  // arming schedule is in the configuration, so the export must carry it through unchanged.
  const Result replay = Run(ReplayArgs("exported", server_->port(), (dir_ / "live").string(), 500));
  ASSERT_EQ(replay.exit_code, 0) << replay.err;
  const std::string marker = "session ";
  const size_t at = replay.err.find(marker);
  ASSERT_NE(at, std::string::npos) << replay.err;
  const std::string session_id = replay.err.substr(at + marker.size(), replay.err.find(' ', at + marker.size()) - at - marker.size());
  const Result exported = Run("sessions export --session " + session_id + " --out_dir " + (dir_ / "bundle").string() +
                              " " + Server(server_->port()));
  ASSERT_EQ(exported.exit_code, 0) << exported.err;
  EXPECT_THAT(exported.out, HasSubstr("effective_config.json"));
  const std::string bundle = ReadFile(dir_ / "bundle" / "export.json");
  EXPECT_THAT(bundle, HasSubstr("\"build_version\""));
  EXPECT_THAT(bundle, HasSubstr("\"config_sha256\""));
  const std::string detect = kCli + " detect --quiet --recording " + kRecording + " --config " +
                             (dir_ / "bundle" / "effective_config.json").string() + " --out_dir " +
                             (dir_ / "offline").string() + " >/dev/null 2>&1";
  ASSERT_EQ(std::system(detect.c_str()), 0);
  EXPECT_EQ(ReadFile(dir_ / "offline" / "episodes.csv"), ReadFile(dir_ / "live" / "episodes.csv"));
  EXPECT_TRUE(ReadFile(dir_ / "offline" / "outputs.csv") == ReadFile(dir_ / "live" / "outputs.csv"));
}

// `hotfire watch` with a viewer's token follows a run streamed at 4x real time by another
// process: it must print every alarm episode `detect` finds, each raised and cleared with the
// episode's times, the flag changes, and end by itself when the replay closes the session.
TEST_F(ReplayTest, WatchPrintsEveryEpisodeOfALiveRunAndEndsWhenItCloses) {
  const std::string writer = TokenOf("mascotte", "writer"), viewer = TokenOf("mascotte", "viewer");
  ASSERT_FALSE(writer.empty());
  ASSERT_FALSE(viewer.empty());
  Result replay{};
  std::thread replayer([&] {
    replay = Run("replay --speed 4 --progress never --recording " + kRecording + " --config " + kConfig +
                     " --run_id watched --batch_samples 50 --out_dir " + (dir_ / "live").string() + " " +
                     Server(server_->port()),
                 writer, "replay");
  });
  // The replay names its session on stderr as soon as it is created.
  std::string session_id;
  for (int i = 0; i < 300 && session_id.empty(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const std::string err = ReadFile(dir_ / "replay.stderr.txt");
    const size_t at = err.find("session ");
    if (at != std::string::npos && err.find(' ', at + 8) != std::string::npos) {
      session_id = err.substr(at + 8, err.find(' ', at + 8) - at - 8);
    }
  }
  ASSERT_FALSE(session_id.empty()) << "the replay did not report its session";
  // Start 30 s of sample time back, so a slow start of the watch cannot miss anything: the
  // labelled leak and its episodes begin 37 s into the run, ~9 s of wall time at 4x.
  const Result watch = Run("watch --session " + session_id + " --history_s 30 --status_s 0 " + Server(server_->port()),
                           viewer, "watch");
  replayer.join();
  ASSERT_EQ(replay.exit_code, 0) << replay.err;
  ASSERT_EQ(watch.exit_code, 0) << watch.err;
  EXPECT_THAT(watch.out, HasSubstr("watching session " + session_id + " (run watched"));
  EXPECT_THAT(watch.out, HasSubstr("session " + session_id + " is now closed"));
  // Every episode of the offline run, cleared with its start and end (the run's T0 is 0).
  std::istringstream episodes(ReadFile(*suite_dir_ / "detect" / "episodes.csv"));
  std::string row;
  std::getline(episodes, row);  // header: detector,direction,flag,start_ns,end_ns
  int checked = 0;
  while (std::getline(episodes, row)) {
    std::vector<std::string> f;
    std::istringstream fields(row);
    for (std::string v; std::getline(fields, v, ',');) f.push_back(v);
    ASSERT_EQ(f.size(), 5u) << row;
    char times[64];
    std::snprintf(times, sizeof times, "%.3f-%.3f s", std::stoll(f[3]) * 1e-9, std::stoll(f[4]) * 1e-9);
    const std::string who = f[0] + " " + f[2] + " (" + f[1] + ")";
    EXPECT_THAT(watch.out, HasSubstr("RAISED   " + who)) << row;
    EXPECT_THAT(watch.out, HasSubstr("CLEARED  " + who + "  episode " + times)) << row;
    ++checked;
  }
  EXPECT_EQ(checked, 16);  // `hotfire detect` finds 16 episodes on the reference run
  // Flag changes are exact in a decimated watch: the first episode's flag going up is printed.
  EXPECT_THAT(watch.out, HasSubstr("p_out_cusum          flags: p_out_below_reference"));
}

TEST_F(ReplayTest, HashTokenPrintsTheSha256OfTheTokenReadFromStdin) {
  // FIPS 180-2's example: SHA-256("abc").
  const std::string command = "printf abc | " + kCli + " tenants hash-token";
  FILE* pipe = ::popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  char line[128] = {};
  ASSERT_NE(std::fgets(line, sizeof line, pipe), nullptr);
  EXPECT_EQ(::pclose(pipe), 0);
  EXPECT_EQ(std::string(line), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad\n");
  const std::string empty = "printf '' | " + kCli + " tenants hash-token 2>/dev/null";
  EXPECT_EQ(WEXITSTATUS(std::system(empty.c_str())), 2);
}

}  // namespace
