// `hotfire detect` on HDF5 recordings, end to end: the reference run converted by
// scripts/csv_to_hdf5.py (layout (a), a group of channel datasets) and rewritten as a table
// (layout (b), a compound dataset) gives byte for byte the outputs.csv and episodes.csv that
// detect writes from the CSV (docs/recordings.md).
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "support/command_result.h"
#include "support/scratch_dir_test.h"

namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using hotfire::testing::ReadFile;
using Result = hotfire::testing::CommandResult;

const std::string kCli = HOTFIRE_CLI_PATH;
const std::string kSource = HOTFIRE_SOURCE_DIR;
const std::string kReferenceRecording = kSource + "/tests/data/reference_run/recording.csv";

// The group of layout (a) rewritten as one compound dataset, its fields in the group's order.
constexpr const char* kToTable = R"(
import sys, h5py, numpy
with h5py.File(sys.argv[1], "a") as f:
    g = f["/acq/run1"]
    names = list(g.keys())  # track_order: the CSV's column order
    rows = numpy.empty(len(g["time_ns"]), dtype=[(n, g[n].dtype) for n in names])
    for n in names:
        rows[n] = g[n][...]
    f["/acq/table"] = rows
)";

class DetectHdf5Test : public hotfire::testing::ScratchDirTest {
 protected:
  DetectHdf5Test() : ScratchDirTest("hotfire_detect_hdf5_") {}
  void SetUp() override {
    ScratchDirTest::SetUp();
    h5_ = (dir_ / "run.h5").string();
  }

  Result Detect(const std::string& recording, const std::string& config, const std::string& out) {
    return Shell(kCli + " detect --quiet --recording '" + recording + "' --config '" + config + "' --out_dir '" +
                 (dir_ / out).string() + "'");
  }
  // The reference run as layout (a) in /acq/run1 and as layout (b) in /acq/table.
  void ConvertReferenceRun() {
    Result r = Shell("/usr/bin/python3 '" + kSource + "/scripts/csv_to_hdf5.py' '" + kReferenceRecording + "' '" +
                     h5_ + "' --group /acq/run1");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::ofstream(dir_ / "to_table.py") << kToTable;
    r = Shell("/usr/bin/python3 '" + (dir_ / "to_table.py").string() + "' '" + h5_ + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  void ExpectSameOutputs(const std::string& a, const std::string& b) {
    const std::string outputs = ReadFile(dir_ / a / "outputs.csv");
    EXPECT_GT(outputs.size(), 1'000'000u);  // 60 000 rows of outputs
    EXPECT_TRUE(outputs == ReadFile(dir_ / b / "outputs.csv")) << a << " vs " << b;
    const std::string episodes = ReadFile(dir_ / a / "episodes.csv");
    EXPECT_FALSE(episodes.empty());
    EXPECT_TRUE(episodes == ReadFile(dir_ / b / "episodes.csv")) << a << " vs " << b;
  }

  std::string h5_;
};

TEST_F(DetectHdf5Test, BothLayoutsGiveTheCsvRunsOutputsByteForByte) {
  ConvertReferenceRun();
  // The reference configuration, and one with a detector of every kind (more channels read).
  for (const std::string& config : {kSource + "/configs/reference_run.json",
                                   kSource + "/tests/data/reference_run/every_kind.json"}) {
    SCOPED_TRACE(config);
    fs::remove_all(dir_ / "csv");
    fs::remove_all(dir_ / "group");
    fs::remove_all(dir_ / "table");
    Result r = Detect(kReferenceRecording, config, "csv");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    r = Detect(h5_ + ":/acq/run1", config, "group");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    r = Detect(h5_ + ":/acq/table", config, "table");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    ExpectSameOutputs("csv", "group");
    ExpectSameOutputs("csv", "table");
  }
}

TEST_F(DetectHdf5Test, AMissingObjectNamesWhatTheFileHoldsAndWritesNothing) {
  ConvertReferenceRun();
  const Result r = Detect(h5_ + ":/acq/run2", kSource + "/configs/reference_run.json", "out");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr(h5_ + ":/acq/run2: no such group or dataset; /acq holds run1, table"));
  EXPECT_FALSE(fs::exists(dir_ / "out" / "outputs.csv"));
  EXPECT_FALSE(fs::exists(dir_ / "out" / "episodes.csv"));
}

}  // namespace
