// The command lines of hotfired, hotfire-health-probe and hotfire-dashboard as people meet them
// (hotfire/cmdline/daemon_flags.h): help, version, typos, bad values, and `hotfired
// --check_tenants`. Real processes; none of them listens on anything.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "hotfire/version.h"
#include "support/command_result.h"

namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;
using hotfire::testing::CommandResult;

const std::string kHotfired = HOTFIRE_HOTFIRED_PATH;
const std::string kProbe = HOTFIRE_HEALTH_PROBE_PATH;
const std::string kDashboard = HOTFIRE_DASHBOARD_PATH;
const std::string kExampleTenants = std::string(HOTFIRE_SOURCE_DIR) + "/deploy/tenants.example.json";

class DaemonCommandLineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("hotfire_cmdline_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  CommandResult Run(const std::string& program, const std::string& args) {
    return hotfire::testing::RunShell(program + " " + args, dir_ / "stdout.txt", dir_ / "stderr.txt");
  }
  std::string Write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return (dir_ / name).string();
  }

  fs::path dir_;
};

TEST_F(DaemonCommandLineTest, HelpExitsZeroAndListsOnlyEachProgramsOwnFlags) {
  struct Case {
    std::string program, usage, own_flag, foreign_flag;
  };
  for (const Case& c : {Case{kHotfired, "Usage: hotfired --tenants FILE", "--drain_timeout_s=X", "--addr="},
                        Case{kProbe, "Usage: hotfire-health-probe", "--timeout_s=X", "--tenants="},
                        Case{kDashboard, "Usage: hotfire-dashboard", "--hotfired=VALUE", "--tenants="}}) {
    for (const char* flag : {"-h", "--help"}) {
      const CommandResult r = Run(c.program, flag);
      EXPECT_EQ(r.exit_code, 0) << c.program << " " << flag << ": " << r.err;
      EXPECT_THAT(r.out, StartsWith(c.usage)) << c.program;
      EXPECT_THAT(r.out, HasSubstr(c.own_flag)) << c.program;
      EXPECT_THAT(r.out, Not(HasSubstr(c.foreign_flag))) << c.program;
      EXPECT_THAT(r.out, Not(HasSubstr("fromenv")));      // Abseil's own flags are not the program's
      EXPECT_THAT(r.out, Not(HasSubstr("_main.cc")));     // nor is where they were defined
      EXPECT_THAT(r.out, Not(HasSubstr("No flags matched")));
    }
  }
}

TEST_F(DaemonCommandLineTest, VersionPrintsTheVersionLineAndExitsZero) {
  for (const auto& [program, name] : {std::pair{kHotfired, "hotfired"}, std::pair{kProbe, "hotfire-health-probe"},
                                      std::pair{kDashboard, "hotfire-dashboard"}}) {
    const CommandResult r = Run(program, "--version");
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(r.out, hotfire::VersionLine(name) + "\n");
  }
}

TEST_F(DaemonCommandLineTest, AnUnknownFlagExitsTwoNamingItAndTheNearestFlag) {
  CommandResult r = Run(kHotfired, "--tenants=" + kExampleTenants + " --drain_timeout=30m");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err, "hotfired: unknown flag --drain_timeout (did you mean --drain_timeout_s?)\n"
                   "hotfired --help lists the flags.\n");
  r = Run(kProbe, "--timeout=2s");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("hotfire-health-probe: unknown flag --timeout (did you mean --timeout_s?)"));
  r = Run(kDashboard, "--hotfird=127.0.0.1:50051");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("hotfire-dashboard: unknown flag --hotfird (did you mean --hotfired?)"));
}

TEST_F(DaemonCommandLineTest, AFlagFilesMistakeIsNamedWithItsLine) {
  const std::string flags = Write("hotfired.flags", "# flags\n--listen=127.0.0.1:0\n--keepalive_time=20s\n");
  const CommandResult r = Run(kHotfired, "--tenants=" + kExampleTenants + " --flagfile=" + flags);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("hotfired: " + flags + ":3: unknown flag --keepalive_time (did you mean --keepalive_s?)"));
}

TEST_F(DaemonCommandLineTest, ABadValueExitsTwoNamingTheFlag) {
  CommandResult r = Run(kHotfired, "--tenants=" + kExampleTenants + " --max_sessions=many");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("hotfired: --max_sessions=many: Illegal value 'many'"));
  r = Run(kHotfired, "--tenants=" + kExampleTenants + " --drain_timeout_s=-1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err, "hotfired: --drain_timeout_s: must be a number of seconds >= 0 (or inf: never), got -1\n");
  r = Run(kHotfired, "--tenants=" + kExampleTenants + " --max_batch_samples=0");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err, "hotfired: --max_batch_samples: must be >= 1, got 0\n");
  r = Run(kProbe, "--timeout_s=0");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err, "hotfire-health-probe: --timeout_s: must be a number of seconds >= 0.001, got 0\n");
}

TEST_F(DaemonCommandLineTest, CheckTenantsSaysOkForTheExampleAndTouchesNoDataDir) {
  const fs::path data = dir_ / "data";
  const CommandResult r = Run(kHotfired, "--check_tenants " + kExampleTenants + " --data_dir=" + data.string());
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, kExampleTenants + ": OK\n");
  EXPECT_EQ(r.err, "");
  EXPECT_FALSE(fs::exists(data));
}

TEST_F(DaemonCommandLineTest, CheckTenantsNamesTheFileAndTheFieldOfEachKindOfMistake) {
  const std::string hash = "6a49e872f335c461b584d636c5dd583ec7b69b9409eb5f8e798d9a183eb8437a";
  struct Case {
    std::string name, json, error;
  };
  const Case cases[] = {
      {"not_json.json", "{\"tenants\": [", "invalid JSON"},
      {"short_hash.json", R"({"tenants": [{"name": "a", "tokens": [{"sha256": "abc", "role": "ROLE_WRITER"}]}]})",
       "tenants[0].tokens[0].sha256"},
      {"zero_quota.json",
       R"({"tenants": [{"name": "a", "tokens": [{"sha256": ")" + hash +
           R"(", "role": "ROLE_WRITER"}], "quotas": {"max_open_sessions": 0}}]})",
       "tenants[0].quotas.max_open_sessions: must be > 0, got 0"},
      {"misspelt_quota.json",
       R"({"tenants": [{"name": "a", "tokens": [{"sha256": ")" + hash +
           R"(", "role": "ROLE_WRITER"}], "quotas": {"max_open_session": 4}}]})",
       "max_open_session"},
  };
  for (const Case& c : cases) {
    const std::string path = Write(c.name, c.json);
    const CommandResult r = Run(kHotfired, "--check_tenants=" + path);
    EXPECT_EQ(r.exit_code, 1) << c.name;
    EXPECT_THAT(r.err, StartsWith("hotfired: " + path + ": ")) << c.name;
    EXPECT_THAT(r.err, HasSubstr(c.error)) << c.name;
    EXPECT_EQ(r.out, "") << c.name;
  }
  const CommandResult missing = Run(kHotfired, "--check_tenants=" + (dir_ / "none.json").string());
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_THAT(missing.err, HasSubstr((dir_ / "none.json").string()));
}

}  // namespace
