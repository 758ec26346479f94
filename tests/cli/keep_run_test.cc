// End to end, `hotfire stream --keep_run`: a DAQ's pipe into the real `hotfire` program, two real
// hotfired on loopback ports (no --data_dir: a killed instance's sessions are gone). The first is
// killed with SIGKILL in the middle of the reference run, after an operator acknowledged its
// first alarm there; the run moves to the second and completes. Its files are `hotfire detect`'s
// byte for byte, every alarm line is printed once (by detector, flag and start), and the second
// server's record of the run holds the acknowledgement made on the first.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "hotfire/client/session_client.h"
#include "support/command_result.h"
#include "support/example_tokens.h"
#include "support/loopback_hotfired.h"

namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using hotfire::testing::ReadFile;

const std::string kSource = HOTFIRE_SOURCE_DIR;
const std::string kCli = HOTFIRE_CLI_PATH;
const std::string kRecording = kSource + "/tests/data/reference_run/recording.csv";
const std::string kConfig = kSource + "/configs/reference_run.json";

// `hotfire <args>` with its stdin a pipe this test writes, stdout and stderr into files.
class PipedCli {
 public:
  PipedCli(const std::vector<std::string>& args, const std::string& token, const fs::path& out, const fs::path& err)
      : out_(out), err_(err) {
    int fds[2];
    if (::pipe(fds) != 0) return;
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(fds[0], 0);
      ::close(fds[1]);
      ::dup2(::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644), 1);
      ::dup2(::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644), 2);
      ::setenv("HOTFIRE_TOKEN", token.c_str(), 1);
      std::vector<std::string> argv_strings = {kCli};
      argv_strings.insert(argv_strings.end(), args.begin(), args.end());
      std::vector<char*> argv;
      for (std::string& a : argv_strings) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    ::close(fds[0]);
    in_ = fds[1];
  }
  ~PipedCli() {
    CloseInput();
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }

  bool Write(const std::string& bytes) {
    size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = ::write(in_, bytes.data() + done, bytes.size() - done);
      if (n <= 0) return false;
      done += static_cast<size_t>(n);
    }
    return true;
  }
  void CloseInput() {
    if (in_ >= 0) ::close(in_);
    in_ = -1;
  }
  // The exit code, once it exits within `timeout`; -1 otherwise.
  int Wait(std::chrono::seconds timeout) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < until) {
      int status;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return -1;
  }
  std::string out() const { return ReadFile(out_); }
  std::string err() const { return ReadFile(err_); }

 private:
  const fs::path out_, err_;
  pid_t pid_ = -1;
  int in_ = -1;
};

// The event ids of the alarm lines printed so far ("... event 7"), in order.
std::vector<uint64_t> EventIds(const std::string& out) {
  std::vector<uint64_t> ids;
  std::istringstream lines(out);
  for (std::string line; std::getline(lines, line);) {
    const size_t at = line.rfind(" event ");
    if (line.starts_with("[") && at != std::string::npos) ids.push_back(std::stoull(line.substr(at + 7)));
  }
  return ids;
}

// Each printed alarm line without its event id (which a moved run renumbers), counted.
std::map<std::string, int> AlarmLines(const std::string& out) {
  std::map<std::string, int> lines_seen;
  std::istringstream lines(out);
  for (std::string line; std::getline(lines, line);) {
    const size_t at = line.rfind(" event ");
    if (line.starts_with("[") && at != std::string::npos) ++lines_seen[line.substr(0, at)];
  }
  return lines_seen;
}

template <typename Predicate>
bool WaitFor(Predicate done, std::chrono::seconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return done();
}

hotfire::client::SessionClient ClientOf(const std::string& address, const std::string& token) {
  hotfire::client::ConnectionOptions options;
  options.target = address;
  options.token = token;
  absl::StatusOr<hotfire::client::SessionClient> client = hotfire::client::SessionClient::Connect(options);
  EXPECT_TRUE(client.ok()) << client.status();
  return *std::move(client);
}

// A fresh folder for one test (SIGPIPE ignored: the tests write to a child's pipe) holding
// detect's outputs of the reference run in detect/; empty when detect failed.
fs::path FreshDirWithDetectsOutputs(const std::string& prefix) {
  ::signal(SIGPIPE, SIG_IGN);
  const fs::path dir = fs::temp_directory_path() / (prefix + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string detect = kCli + " detect --quiet --recording " + kRecording + " --config " + kConfig +
                             " --out_dir " + (dir / "detect").string() + " >/dev/null 2>&1";
  if (std::system(detect.c_str()) != 0) return {};
  return dir;
}

TEST(KeepRunTest, ARunWhoseServerIsKilledMovesToTheNextServerAndCompletesAsDetectWould) {
  const fs::path dir = FreshDirWithDetectsOutputs("hotfire_keep_run_");
  ASSERT_FALSE(dir.empty());
  hotfire::testing::LoopbackHotfired first(dir, "first");
  hotfire::testing::LoopbackHotfired second(dir, "second");
  ASSERT_GT(first.port(), 0) << first.log();
  ASSERT_GT(second.port(), 0) << second.log();
  const std::string writer = hotfire::testing::ExampleToken("mascotte", "writer");
  const std::string operator_token = hotfire::testing::ExampleToken("mascotte", "operator");
  ASSERT_FALSE(writer.empty());
  ASSERT_FALSE(operator_token.empty());

  std::vector<std::string> lines;
  {
    std::ifstream in(kRecording);
    for (std::string line; std::getline(in, line);) lines.push_back(line + "\n");
  }
  ASSERT_EQ(lines.size(), 60'001u);  // the header, then one sample a millisecond
  size_t written = 0;
  PipedCli cli({"stream", "--server", first.address(), "--keep_run", "--keep_run_servers", second.address(),
                "--keep_run_move_after_s", "2", "--config", kConfig, "--run_id", "kept_run", "--out_dir",
                (dir / "out").string()},
               writer, dir / "stream.stdout.txt", dir / "stream.stderr.txt");
  auto write_through = [&](size_t line) {
    std::string chunk;
    for (; written < line; ++written) chunk += lines[written];
    return cli.Write(chunk);
  };

  // Up to 38 s: the first alarm (p_out_cusum from 37.363 s) is raised and printed.
  ASSERT_TRUE(write_through(1 + 38'000));
  ASSERT_TRUE(WaitFor([&] { return !EventIds(cli.out()).empty(); }, std::chrono::seconds(60)))
      << cli.err() << first.log();
  const uint64_t raised = EventIds(cli.out()).front();
  ASSERT_THAT(cli.out(), HasSubstr("RAISED   p_out_cusum p_out_below_reference (s2)  event " + std::to_string(raised)));

  // An operator acknowledges it on the first server, out of band (the dashboard's way).
  const hotfire::client::SessionClient on_first = ClientOf(first.address(), operator_token);
  absl::StatusOr<std::vector<hotfire::v1::Session>> listed = on_first.ListAll(/*include_closed=*/false);
  ASSERT_TRUE(listed.ok()) << listed.status();
  ASSERT_EQ(listed->size(), 1u);
  hotfire::v1::Acknowledge ack;
  ack.set_event_id(raised);
  ack.set_by("night-shift");
  ack.set_note("seen on the bench");
  absl::StatusOr<hotfire::v1::AlarmEvent> acked = on_first.AcknowledgeAlarm(listed->front().session_id(), ack);
  ASSERT_TRUE(acked.ok()) << acked.status();

  // Events come in id order on the stream: a line with an id past the acknowledgement's means the
  // client has its ACKNOWLEDGED event too. Then the first server dies.
  ASSERT_TRUE(write_through(1 + 41'000));
  ASSERT_TRUE(WaitFor([&] { return EventIds(cli.out()).back() > acked->id(); }, std::chrono::seconds(60)))
      << cli.out() << cli.err();
  first.Kill();
  ASSERT_TRUE(write_through(lines.size()));
  cli.CloseInput();
  const int exit_code = cli.Wait(std::chrono::seconds(120));
  const std::string out = cli.out();
  const std::string err = cli.err();
  ASSERT_EQ(exit_code, 0) << out << err << second.log();

  EXPECT_THAT(err, HasSubstr("the run moved to " + second.address()));
  EXPECT_THAT(out, HasSubstr("run moved 1 time"));
  EXPECT_THAT(out, HasSubstr("samples: 60000 processed"));
  const std::string detect_outputs = ReadFile(dir / "detect" / "outputs.csv");
  EXPECT_GT(detect_outputs.size(), 1'000'000u);
  EXPECT_TRUE(ReadFile(dir / "out" / "outputs.csv") == detect_outputs) << "outputs.csv differs from detect's";
  EXPECT_EQ(ReadFile(dir / "out" / "episodes.csv"), ReadFile(dir / "detect" / "episodes.csv"));

  // Each of detect's 16 episodes printed once raised and once cleared, the ids never repeated.
  const std::map<std::string, int> alarm_lines = AlarmLines(out);
  int raised_lines = 0, cleared_lines = 0;
  for (const auto& [line, count] : alarm_lines) {
    EXPECT_EQ(count, 1) << line;
    raised_lines += line.find("RAISED") != std::string::npos;
    cleared_lines += line.find("CLEARED") != std::string::npos;
  }
  EXPECT_EQ(raised_lines, 16);
  EXPECT_EQ(cleared_lines, 16);
  const std::vector<uint64_t> ids = EventIds(out);
  for (size_t i = 1; i < ids.size(); ++i) EXPECT_LT(ids[i - 1], ids[i]);

  // The second server's record of the run (its summary, asked again) has the acknowledgement.
  const hotfire::client::SessionClient on_second = ClientOf(second.address(), writer);
  absl::StatusOr<std::vector<hotfire::v1::Session>> runs = on_second.ListAll(/*include_closed=*/true);
  ASSERT_TRUE(runs.ok()) << runs.status();
  ASSERT_EQ(runs->size(), 1u);
  EXPECT_EQ(runs->front().run_id(), "kept_run");
  absl::StatusOr<hotfire::v1::RunSummary> summary = on_second.CloseSession(runs->front().session_id(), "again");
  ASSERT_TRUE(summary.ok()) << summary.status();
  int acks = 0;
  for (const hotfire::v1::AlarmEvent& e : summary->alarms()) {
    if (e.kind() != hotfire::v1::AlarmEvent::KIND_ACKNOWLEDGED) continue;
    ++acks;
    EXPECT_EQ(e.detector_name(), "p_out_cusum");
    EXPECT_EQ(e.start_ns(), 37'363'000'000);
    EXPECT_EQ(e.acknowledged_by(), "night-shift");
    EXPECT_EQ(e.note(), "seen on the bench");
  }
  EXPECT_EQ(acks, 1);
  fs::remove_all(dir);
}

}  // namespace

namespace {

// The keep-the-run flags are checked before anything connects: usage errors (exit 2) naming them.
// Past --keep_run_max_mb the firing is still watched: the run goes on unkept, and says so once.
TEST(KeepRunTest, ARunPastTheKeepLimitGoesOnStreamingUnkeptAndSaysSo) {
  const fs::path dir = FreshDirWithDetectsOutputs("hotfire_keep_limit_");
  ASSERT_FALSE(dir.empty());
  hotfire::testing::LoopbackHotfired server(dir, "only");
  ASSERT_GT(server.port(), 0) << server.log();
  const std::string writer = hotfire::testing::ExampleToken("mascotte", "writer");
  ASSERT_FALSE(writer.empty());
  // The reference run's 60 000 samples of 5 channels count 60 000 x 48 bytes = 2.75 MiB, over 1 MiB.
  PipedCli cli({"stream", "--server", server.address(), "--keep_run", "--keep_run_max_mb", "1", "--config", kConfig,
                "--run_id", "kept_past_limit", "--out_dir", (dir / "out").string()},
               writer, dir / "stream.stdout.txt", dir / "stream.stderr.txt");
  ASSERT_TRUE(cli.Write(ReadFile(kRecording)));
  cli.CloseInput();
  const int exit_code = cli.Wait(std::chrono::seconds(120));
  const std::string err = cli.err();
  ASSERT_EQ(exit_code, 0) << cli.out() << err << server.log();
  EXPECT_THAT(err, HasSubstr("the samples kept since T0 reached --keep_run_max_mb (1 MiB, "));
  EXPECT_THAT(err, HasSubstr("keeping the run stops here; it goes on streaming to session s-"));
  size_t said = 0;
  for (size_t at = err.find("keeping the run stops here"); at != std::string::npos;
       at = err.find("keeping the run stops here", at + 1)) {
    ++said;
  }
  EXPECT_EQ(said, 1u);
  EXPECT_THAT(cli.out(), HasSubstr("samples: 60000 processed"));
  EXPECT_TRUE(ReadFile(dir / "out" / "outputs.csv") == ReadFile(dir / "detect" / "outputs.csv"))
      << "outputs.csv differs from detect's";
  EXPECT_EQ(ReadFile(dir / "out" / "episodes.csv"), ReadFile(dir / "detect" / "episodes.csv"));
  fs::remove_all(dir);
}

TEST(KeepRunTest, KeepRunFlagsWithoutKeepRunOrOutOfRangeAreUsageErrorsNamingTheFlag) {
  const fs::path dir = fs::temp_directory_path() / ("hotfire_keep_run_flags_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string stream = kCli + " stream --config " + kConfig + " --run_id r --server 127.0.0.1:1 </dev/null ";
  struct Case {
    std::string flags;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"--keep_run_servers 127.0.0.1:2",
       "hotfire stream: --keep_run_max_mb, --keep_run_servers, --keep_run_move_after_s and --keep_run_max_moves "
       "need --keep_run"},
      {"--keep_run --keep_run_max_mb 0", "hotfire stream: --keep_run_max_mb: must be in (0, 1048576], got 0"},
      {"--keep_run --keep_run_move_after_s -1", "hotfire stream: --keep_run_move_after_s: must be in (0, 86400], got -1"},
      {"--keep_run --keep_run_max_moves 101", "hotfire stream: --keep_run_max_moves: must be in [0, 100], got 101"},
  };
  for (const Case& c : cases) {
    const hotfire::testing::CommandResult r =
        hotfire::testing::RunShell(stream + c.flags, dir / "out.txt", dir / "err.txt");
    EXPECT_EQ(r.exit_code, 2) << c.flags << "\n" << r.err;
    EXPECT_THAT(r.err, HasSubstr(c.message)) << c.flags;
  }
  fs::remove_all(dir);
}

}  // namespace
