// scripts/csv_to_hdf5.py, run for real (/usr/bin/python3 with Debian's h5py), against the HDF5
// reader: the reference run converted to HDF5 reads back, through OpenHdf5Recording, the very
// samples ReadRecordingCsv reads from the CSV, bit for bit. An "e2e" test: it starts a process.
#include <stdlib.h>
#include <sys/wait.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "gtest/gtest.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/formats/recording_hdf5.h"

namespace hotfire::formats {
namespace {

namespace fs = std::filesystem;

class CsvToHdf5Test : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = ::testing::TempDir() + "/csv_to_hdf5_XXXXXX";
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { fs::remove_all(dir_); }

  // The converter's exit code; its output goes to `dir_/converter.log`.
  int Convert(const std::string& csv, const std::string& out, const std::string& flags = "") {
    const std::string command = "/usr/bin/python3 '" HOTFIRE_SOURCE_DIR "/scripts/csv_to_hdf5.py' '" + csv +
                                "' '" + out + "' " + flags + " > '" + (dir_ / "converter.log").string() +
                                "' 2>&1";
    const int status = std::system(command.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  std::string Log() const {
    std::ifstream in(dir_ / "converter.log");
    return std::string(std::istreambuf_iterator<char>(in), {});
  }

  fs::path dir_;
};

TEST_F(CsvToHdf5Test, ReferenceRunReadsBackTheCsvSamplesBitForBit) {
  const std::string csv = HOTFIRE_SOURCE_DIR "/tests/data/reference_run/recording.csv";
  const std::string h5 = (dir_ / "run.h5").string();
  // Small blocks on the converter's side too, so that its appending is exercised.
  ASSERT_EQ(Convert(csv, h5, "--group /acq/run1 --block_rows 7000"), 0) << Log();

  absl::StatusOr<Recording> expected = ReadRecordingCsv(csv);
  ASSERT_TRUE(expected.ok()) << expected.status();
  ASSERT_EQ(expected->size(), 60000);  // the reference run: 60 s at 1 kHz

  absl::StatusOr<std::unique_ptr<RecordingReader>> reader = OpenHdf5Recording(h5 + ":/acq/run1");
  ASSERT_TRUE(reader.ok()) << reader.status();
  EXPECT_EQ((*reader)->channel_names(), expected->channel_names);  // the CSV's column order
  int64_t row = 0;
  SampleBlock block;
  while (true) {
    absl::StatusOr<int64_t> n = (*reader)->Read(4096, &block);
    ASSERT_TRUE(n.ok()) << n.status();
    if (*n == 0) break;
    for (int64_t i = 0; i < *n; ++i, ++row) {
      ASSERT_LT(row, expected->size());
      ASSERT_EQ(block.time_ns[i], expected->time_ns[row]) << row;
      for (size_t c = 0; c < block.columns.size(); ++c) {
        ASSERT_EQ(std::bit_cast<uint64_t>(block.columns[c][i]), std::bit_cast<uint64_t>(expected->columns[c][row]))
            << expected->channel_names[c] << " row " << row;
      }
    }
  }
  EXPECT_EQ(row, expected->size());
}

TEST_F(CsvToHdf5Test, TimeSecondsBecomeExactNanosecondsAndNanStaysNan) {
  const std::string csv = (dir_ / "s.csv").string();
  std::ofstream(csv) << "time_s;p;q\n0.001;1.5;\n0.002;nan;-2\n1.000000001;3;4\n";
  const std::string h5 = (dir_ / "s.h5").string();
  ASSERT_EQ(Convert(csv, h5), 0) << Log();
  absl::StatusOr<std::unique_ptr<RecordingReader>> reader = OpenHdf5Recording(h5);
  ASSERT_TRUE(reader.ok()) << reader.status();
  SampleBlock block;
  ASSERT_EQ(*(*reader)->Read(10, &block), 3);
  EXPECT_EQ(block.time_ns, (std::vector<int64_t>{1000000, 2000000, 1000000001}));
  EXPECT_EQ(block.columns[0][0], 1.5);
  EXPECT_TRUE(std::isnan(block.columns[0][1]));
  EXPECT_TRUE(std::isnan(block.columns[1][0]));
  EXPECT_EQ(block.columns[1][2], 4.0);
}

TEST_F(CsvToHdf5Test, BadCellFailsNamingLineAndColumnAndLeavesNoFile) {
  const std::string csv = (dir_ / "bad.csv").string();
  std::ofstream(csv) << "time_ns,p\n0,1\n1000,x1\n";
  const std::string h5 = (dir_ / "bad.h5").string();
  EXPECT_EQ(Convert(csv, h5), 1);
  EXPECT_EQ(Log(), "csv_to_hdf5: " + csv + ":3:2: 'x1' is not a number\n");
  for (const auto& entry : fs::directory_iterator(dir_)) {
    EXPECT_EQ(entry.path().extension() == ".h5" || entry.path().string().find(".tmp-") != std::string::npos,
              false)
        << entry.path();
  }
}

// h5py's own LZF filter is not in Debian's libhdf5: the read fails with HDF5's reason, not with
// its plugin search ("can't open directory: .../plugins").
TEST_F(CsvToHdf5Test, DatasetCompressedWithAFilterHdf5LacksNamesTheFilter) {
  const std::string h5 = (dir_ / "lzf.h5").string();
  const std::string command = "/usr/bin/python3 -c \"import h5py, numpy; f = h5py.File('" + h5 +
                              "', 'w'); f.create_dataset('time_ns', data=numpy.arange(10), compression='lzf'); "
                              "f.close()\"";
  ASSERT_EQ(std::system(command.c_str()), 0);
  absl::StatusOr<std::unique_ptr<RecordingReader>> reader = OpenHdf5Recording(h5);
  ASSERT_TRUE(reader.ok()) << reader.status();
  SampleBlock block;
  const absl::Status status = (*reader)->Read(100, &block).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(status.message()),
            h5 + ":/time_ns[0]: cannot read rows 0 to 9: required filter 'lzf' is not registered");
}

}  // namespace
}  // namespace hotfire::formats
