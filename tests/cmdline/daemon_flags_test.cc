#include "hotfire/cmdline/daemon_flags.h"

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/flags/reflection.h"
#include "gtest/gtest.h"

// This file plays a program's main file: these are its flags.
ABSL_FLAG(double, drain_timeout_s, 900, "seconds open runs may go on");
ABSL_FLAG(int32_t, max_sessions, 100, "open sessions");
ABSL_FLAG(std::string, tenants, "", "tenants file");
ABSL_FLAG(bool, require_routing_key, false, "refuse calls without a run id");

namespace hotfire::cmdline {
namespace {

const Program kProgram{.name = "testd", .usage = "testd --tenants FILE", .flags_file = __FILE__};

class CheckCommandLineTest : public ::testing::Test {
 protected:
  absl::FlagSaver saver_;  // every test starts from the defaults

  std::string WriteFile(const std::string& name, const std::string& text) {
    const std::filesystem::path path = std::filesystem::path(::testing::TempDir()) / name;
    std::ofstream(path) << text;
    return path.string();
  }
};

TEST_F(CheckCommandLineTest, AcceptsEverySpellingAbseilDoesAndParsesTheValues) {
  absl::StatusOr<Request> r = CheckCommandLine(
      {"--drain_timeout_s=5", "--max_sessions", "7", "-tenants=t.json", "--require_routing_key"}, kProgram);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(*r, Request::kRun);
  EXPECT_EQ(absl::GetFlag(FLAGS_drain_timeout_s), 5);
  EXPECT_EQ(absl::GetFlag(FLAGS_max_sessions), 7);
  EXPECT_EQ(absl::GetFlag(FLAGS_tenants), "t.json");
  EXPECT_TRUE(absl::GetFlag(FLAGS_require_routing_key));
  ASSERT_TRUE(CheckCommandLine({"--norequire_routing_key"}, kProgram).ok());
  EXPECT_FALSE(absl::GetFlag(FLAGS_require_routing_key));
}

TEST_F(CheckCommandLineTest, AnUnknownFlagIsNamedWithTheNearestOfTheProgramsFlags) {
  const absl::StatusOr<Request> r = CheckCommandLine({"--tenants=t.json", "--drain_timeout=30m"}, kProgram);
  ASSERT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(r.status().message(), "unknown flag --drain_timeout (did you mean --drain_timeout_s?)");
  EXPECT_EQ(CheckCommandLine({"--frobnicate"}, kProgram).status().message(), "unknown flag --frobnicate");
  // Abseil's --undefok lets named unknown flags through, wherever it stands.
  EXPECT_TRUE(CheckCommandLine({"--frobnicate=1", "--nowhatever", "--undefok=frobnicate,whatever"}, kProgram).ok());
}

TEST_F(CheckCommandLineTest, HelpAndVersionWinOverWhatFollowsThem) {
  EXPECT_EQ(*CheckCommandLine({"-h", "--no_such_flag"}, kProgram), Request::kHelp);
  EXPECT_EQ(*CheckCommandLine({"--help"}, kProgram), Request::kHelp);
  EXPECT_EQ(*CheckCommandLine({"--version", "--max_sessions=x"}, kProgram), Request::kVersion);
}

TEST_F(CheckCommandLineTest, ABadValueAMissingValueAndAPositionalArgumentAreErrors) {
  EXPECT_EQ(CheckCommandLine({"--max_sessions=many"}, kProgram).status().message(),
            "--max_sessions=many: Illegal value 'many' specified for flag 'max_sessions'");
  EXPECT_EQ(CheckCommandLine({"--tenants"}, kProgram).status().message(), "--tenants needs a value (--tenants=VALUE)");
  EXPECT_EQ(CheckCommandLine({"serve"}, kProgram).status().message(),
            "unexpected argument 'serve' (flags are --name=value)");
}

TEST_F(CheckCommandLineTest, AFlagFilesErrorsNameItsPathAndLine) {
  const std::string good = WriteFile("good.flags", "# comment\n\n  --max_sessions=9\n--require_routing_key\n");
  ASSERT_TRUE(CheckCommandLine({"--flagfile=" + good}, kProgram).ok());
  EXPECT_EQ(absl::GetFlag(FLAGS_max_sessions), 9);
  const std::string bad = WriteFile("bad.flags", "--max_sessions=9\n# comment\n--idle_timeout_s=60\n");
  EXPECT_EQ(CheckCommandLine({"--flagfile", bad}, kProgram).status().message(),
            bad + ":3: unknown flag --idle_timeout_s");
  EXPECT_EQ(CheckCommandLine({"--flagfile=/nonexistent/x.flags"}, kProgram).status().message(),
            "--flagfile=/nonexistent/x.flags: cannot read the file");
}

TEST(HelpTextTest, ListsOnlyTheProgramsOwnFlagsSortedWithDefaultsAndNoPaths) {
  const std::string help = HelpText(kProgram);
  EXPECT_EQ(help.rfind("Usage: testd --tenants FILE\n\nFlags:\n"
                       "  --drain_timeout_s=X  (default: 900)\n      seconds open runs may go on\n"
                       "  --max_sessions=N  (default: 100)\n      open sessions\n"
                       "  --require_routing_key  (default: false)\n      refuse calls without a run id\n"
                       "  --tenants=VALUE  (default: \"\")\n      tenants file\n\n",
                       0),
            0u)
      << help;
  EXPECT_EQ(help.find("flagfile\n"), std::string::npos);           // Abseil's own flags are not listed as flags
  EXPECT_EQ(help.find(__FILE__), std::string::npos);               // no build-machine path
  EXPECT_NE(help.find("--flagfile=FILE"), std::string::npos);      // but named among what every program takes
}

TEST(ProgramFlagNamesTest, AreTheOwnFlagsAndTheCommonOnes) {
  EXPECT_EQ(ProgramFlagNames(kProgram), (std::vector<std::string>{"drain_timeout_s", "max_sessions",
                                                                   "require_routing_key", "tenants", "flagfile", "help",
                                                                   "version"}));
}

}  // namespace
}  // namespace hotfire::cmdline
