// The installed C++ client as an outside project sees it (cmake/HotfireExport.cmake): this
// build installed into a temporary prefix with `cmake --install --component client-dev`, the
// example consumer (examples/client_consumer/) configured and built against that prefix alone
// (CMAKE_PREFIX_PATH), and run against a real hotfired on a loopback port. What it prints must be
// the offline engine's outputs (`hotfire detect` on the same samples), number for number.
#include <unistd.h>

#include <charconv>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "absl/status/statusor.h"
#include "hotfire/formats/outputs_csv.h"
#include "support/command_result.h"
#include "support/example_tokens.h"
#include "support/loopback_hotfired.h"

namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;
using hotfire::testing::ReadFile;
using hotfire::testing::RunShell;

const std::string kSource = HOTFIRE_SOURCE_DIR;
const std::string kConfig = kSource + "/configs/reference_run.json";
constexpr int kSamples = 2000;  // 2 s of the reference run: past every detector's warm-up

std::string Shortest(double value) {
  char text[64];
  const std::to_chars_result r = std::to_chars(text, text + sizeof text, value);
  return r.ec == std::errc() ? std::string(text, r.ptr) : "?";
}

std::string Quoted(const fs::path& path) { return "'" + path.string() + "'"; }

class ClientPackageTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("hotfire_package_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  hotfire::testing::CommandResult Run(const std::string& command, const std::string& name) {
    return RunShell(command, dir_ / (name + ".out"), dir_ / (name + ".err"));
  }

  fs::path dir_;
};

TEST_F(ClientPackageTest, AnOutsideProjectBuildsOnTheInstalledClientAndStreamsTheEnginesOutputs) {
  const fs::path prefix = dir_ / "prefix";
  const hotfire::testing::CommandResult installed =
      Run(std::string(HOTFIRE_CMAKE_COMMAND) + " --install " + Quoted(HOTFIRE_BINARY_DIR) + " --prefix " +
              Quoted(prefix) + " --component client-dev",
          "install");
  ASSERT_EQ(installed.exit_code, 0) << installed.out << installed.err;

  // The package: its config, and targets that name neither the metrics library nor the web server.
  const fs::path package = prefix / "lib" / "cmake" / "Hotfire";
  ASSERT_TRUE(fs::exists(package / "HotfireConfig.cmake"));
  ASSERT_TRUE(fs::exists(package / "HotfireConfigVersion.cmake"));
  std::string targets;
  for (const fs::directory_entry& e : fs::directory_iterator(package)) targets += ReadFile(e.path());
  EXPECT_THAT(targets, HasSubstr("Hotfire::client"));
  EXPECT_THAT(targets, Not(HasSubstr("prometheus")));
  EXPECT_THAT(targets, Not(HasSubstr("civetweb")));
  EXPECT_THAT(targets, Not(HasSubstr(kSource))) << "an exported path points into the source tree";
  EXPECT_TRUE(fs::exists(prefix / "include" / "hotfire" / "client" / "sample_streamer.h"));
  EXPECT_TRUE(fs::exists(prefix / "include" / "hotfire" / "v1" / "session_service.grpc.pb.h"));
  EXPECT_TRUE(fs::exists(prefix / "share" / "hotfire" / "proto" / "hotfire" / "v1" / "session_service.proto"));

  // The consumer, configured with nothing but the prefix (ccache when this build used it).
  const fs::path consumer = dir_ / "consumer";
  const hotfire::testing::CommandResult configured =
      Run(std::string(HOTFIRE_CMAKE_COMMAND) + " -S " + Quoted(kSource + "/examples/client_consumer") + " -B " +
              Quoted(consumer) + " -G '" + HOTFIRE_CMAKE_GENERATOR + "' -DCMAKE_PREFIX_PATH=" + Quoted(prefix) +
              " -DCMAKE_CXX_COMPILER=" + Quoted(HOTFIRE_CXX_COMPILER) + " '-DCMAKE_CXX_COMPILER_LAUNCHER=" +
              HOTFIRE_CXX_COMPILER_LAUNCHER + "'",
          "configure");
  ASSERT_EQ(configured.exit_code, 0) << configured.out << configured.err;
  const hotfire::testing::CommandResult built =
      Run(std::string(HOTFIRE_CMAKE_COMMAND) + " --build " + Quoted(consumer), "build");
  ASSERT_EQ(built.exit_code, 0) << built.out << built.err;

  // The samples: the reference run's first kSamples, and the offline tool's outputs for them.
  std::istringstream full(ReadFile(kSource + "/tests/data/reference_run/recording.csv"));
  std::ofstream truncated(dir_ / "recording.csv");
  std::string line;
  for (int i = 0; i <= kSamples && std::getline(full, line); ++i) truncated << line << '\n';
  truncated.close();
  const hotfire::testing::CommandResult detected =
      Run(std::string(HOTFIRE_CLI_PATH) + " detect --quiet --recording " + Quoted(dir_ / "recording.csv") +
              " --config " + Quoted(kConfig) + " --out_dir " + Quoted(dir_ / "detect"),
          "detect");
  ASSERT_EQ(detected.exit_code, 0) << detected.err;
  absl::StatusOr<hotfire::formats::OutputsTable> table =
      hotfire::formats::ReadOutputsCsv((dir_ / "detect" / "outputs.csv").string());
  ASSERT_TRUE(table.ok()) << table.status();
  ASSERT_EQ(table->time_ns.size(), static_cast<size_t>(kSamples));
  std::string expected = "t_ns,detector,residual,delta,s1,s2,flags\n";
  for (size_t i = 0; i < table->time_ns.size(); ++i) {
    for (size_t d = 0; d < table->columns.detector_names.size(); ++d) {
      const hotfire::DetectorOutput& o = table->rows[i][d];
      const unsigned flags = (o.flag_s1 ? 1u : 0u) | (o.flag_s2 ? 2u : 0u) | (o.delta_at_floor ? 4u : 0u);
      expected += std::to_string(table->time_ns[i]) + "," + table->columns.detector_names[d] + "," +
                  Shortest(o.residual) + "," + Shortest(o.delta) + "," + Shortest(o.s1) + "," + Shortest(o.s2) +
                  "," + std::to_string(flags) + "\n";
    }
  }

  hotfire::testing::LoopbackHotfired hotfired(dir_);
  ASSERT_GT(hotfired.port(), 0) << hotfired.log();
  const hotfire::testing::CommandResult ran =
      Run("HOTFIRE_TOKEN=" + hotfire::testing::ExampleToken("demo", "writer") + " " +
              Quoted(consumer / "client_consumer") + " " + hotfired.address() + " " + Quoted(kConfig) + " " +
              Quoted(dir_ / "recording.csv") + " " + std::to_string(kSamples) + " package-test-run",
          "consumer");
  ASSERT_EQ(ran.exit_code, 0) << ran.err << hotfired.log();
  const size_t closed = ran.out.rfind("closed ");
  ASSERT_NE(closed, std::string::npos) << ran.out;
  EXPECT_EQ(ran.out.substr(0, closed), expected);
  EXPECT_THAT(ran.out.substr(closed), HasSubstr(" " + std::to_string(kSamples) + " samples "));
}

}  // namespace
