#include "hotfire/formats/outputs_csv.h"

#include <bit>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "hotfire/formats/text_file.h"

namespace hotfire::formats {
namespace {

namespace fs = std::filesystem;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

class OutputsCsvTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = ::testing::TempDir() + "/outputs_csv_XXXXXX";
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

OutputColumnsSpec TwoDetectors() {
  return {{"ekf", "rls"},
          {{"p_out_below_model", "p_out_above_model"}, {"c_above_reference", "c_below_reference"}}};
}

TEST_F(OutputsCsvTest, WritesTheDocumentedHeaderAndRows) {
  const std::string path = dir_ / "outputs.csv";
  absl::StatusOr<OutputsCsvWriter> writer = OutputsCsvWriter::Open(path, TwoDetectors());
  ASSERT_TRUE(writer.ok()) << writer.status();
  DetectorOutput ekf;
  ekf.residual = 12.5;
  ekf.delta = 0.1;
  ekf.s1 = 3.0;
  ekf.s2 = 0.0;
  ekf.flag_s1 = true;
  ekf.state = DetectorState::kMonitoring;
  ekf.estimate = 2.5e6;
  ekf.nis = 0.25;
  DetectorOutput rls;  // defaults: warming up, NaN residual and delta
  DetectorOutput invalid;
  invalid.state = DetectorState::kInputInvalid;
  invalid.input_fault = InputFault::kNegativePressureDrop;
  invalid.s2 = -0.0;
  invalid.flag_s2 = true;
  invalid.covariance = 1e-300;
  invalid.delta_at_floor = true;
  const std::vector<DetectorOutput> row1 = {ekf, rls};
  const std::vector<DetectorOutput> row2 = {rls, invalid};
  writer->Append(1'000'000, row1);
  writer->Append(2'000'000, row2);
  EXPECT_EQ(writer->rows(), 2);
  EXPECT_FALSE(fs::exists(path));  // not before Commit
  ASSERT_TRUE(writer->Commit().ok());
  EXPECT_EQ(*ReadTextFile(path),
            "time_ns,"
            "ekf.residual,ekf.delta,ekf.s1,ekf.s2,ekf.p_out_below_model,ekf.p_out_above_model,"
            "ekf.state,ekf.input_fault,ekf.estimate,ekf.nis,ekf.covariance,ekf.delta_at_floor,"
            "rls.residual,rls.delta,rls.s1,rls.s2,rls.c_above_reference,rls.c_below_reference,"
            "rls.state,rls.input_fault,rls.estimate,rls.nis,rls.covariance,rls.delta_at_floor\n"
            "1000000,12.5,0.1,3,0,1,0,monitoring,none,2500000,0.25,nan,0,"
            "nan,nan,0,0,0,0,warming_up,none,nan,nan,nan,0\n"
            "2000000,nan,nan,0,0,0,0,warming_up,none,nan,nan,nan,0,"
            "nan,nan,0,-0,0,1,input_invalid,negative_pressure_drop,nan,nan,1e-300,1\n");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 1);
}

TEST_F(OutputsCsvTest, HeaderLineMatchesWhatOpenWrites) {
  const OutputColumnsSpec spec = {{"d.1"}, {{"up", "down"}}};
  EXPECT_EQ(OutputsCsvWriter::HeaderLine(spec),
            "time_ns,d.1.residual,d.1.delta,d.1.s1,d.1.s2,d.1.up,d.1.down,d.1.state,"
            "d.1.input_fault,d.1.estimate,d.1.nis,d.1.covariance,d.1.delta_at_floor");
}

class OutputsRoundTripTest : public OutputsCsvTest, public ::testing::WithParamInterface<uint64_t> {};

TEST_P(OutputsRoundTripTest, ReadsBackEveryFieldBitForBit) {
  std::mt19937_64 rng(GetParam());
  const std::string path = dir_ / "outputs.csv";
  const OutputColumnsSpec spec = {{"a", "b.c", "d"}, {{"x", "y"}, {"hi", "lo"}, {"flag_s1", "flag_s2"}}};
  absl::StatusOr<OutputsCsvWriter> writer = OutputsCsvWriter::Open(path, spec);
  ASSERT_TRUE(writer.ok()) << writer.status();
  std::vector<std::vector<DetectorOutput>> rows;
  std::vector<int64_t> times;
  const auto random_double = [&rng]() {
    switch (rng() % 4) {
      case 0: return kNaN;
      case 1: return std::bit_cast<double>(rng());  // any bit pattern, inf and subnormals included
      default: return std::ldexp(static_cast<double>(rng() >> 11), -40) - 1e3;
    }
  };
  for (int i = 0; i < 300; ++i) {
    std::vector<DetectorOutput> row(3);
    for (DetectorOutput& out : row) {
      out.residual = random_double();
      out.delta = random_double();
      out.s1 = random_double();
      out.s2 = random_double();
      out.flag_s1 = rng() % 2;
      out.flag_s2 = rng() % 2;
      out.state = static_cast<DetectorState>(rng() % 5);
      out.input_fault = static_cast<InputFault>(rng() % kInputFaultCount);
      out.estimate = random_double();
      out.nis = random_double();
      out.covariance = random_double();
      out.delta_at_floor = rng() % 2;
    }
    times.push_back(i * 1'000'000 + static_cast<int64_t>(rng() % 1000));
    writer->Append(times.back(), row);
    rows.push_back(row);
  }
  ASSERT_TRUE(writer->Commit().ok());

  absl::StatusOr<OutputsTable> table = ReadOutputsCsv(path);
  ASSERT_TRUE(table.ok()) << table.status();
  EXPECT_EQ(table->columns.detector_names, spec.detector_names);
  EXPECT_EQ(table->columns.flag_names, spec.flag_names);
  EXPECT_EQ(table->time_ns, times);
  ASSERT_EQ(table->rows.size(), rows.size());
  const auto same = [](double a, double b) {
    return std::isnan(a) ? std::isnan(b) : std::bit_cast<uint64_t>(a) == std::bit_cast<uint64_t>(b);
  };
  for (size_t i = 0; i < rows.size(); ++i) {
    for (size_t d = 0; d < 3; ++d) {
      const DetectorOutput& w = rows[i][d];
      const DetectorOutput& r = table->rows[i][d];
      EXPECT_TRUE(same(w.residual, r.residual) && same(w.delta, r.delta) && same(w.s1, r.s1) &&
                  same(w.s2, r.s2) && same(w.estimate, r.estimate) && same(w.nis, r.nis) &&
                  same(w.covariance, r.covariance))
          << "row " << i << " detector " << d;
      EXPECT_EQ(w.flag_s1, r.flag_s1);
      EXPECT_EQ(w.flag_s2, r.flag_s2);
      EXPECT_EQ(w.state, r.state);
      EXPECT_EQ(w.input_fault, r.input_fault);
      EXPECT_EQ(w.delta_at_floor, r.delta_at_floor);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Seeds, OutputsRoundTripTest, ::testing::Values(7u, 11u, 1234u));

TEST_F(OutputsCsvTest, DestroyingWithoutCommitLeavesNoFile) {
  const std::string path = dir_ / "outputs.csv";
  {
    absl::StatusOr<OutputsCsvWriter> writer = OutputsCsvWriter::Open(path, TwoDetectors());
    ASSERT_TRUE(writer.ok());
    const std::vector<DetectorOutput> row(2);
    writer->Append(0, row);
  }
  EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(OutputsCsvTest, RowOfTheWrongWidthFailsCommitAndLeavesNoFile) {
  const std::string path = dir_ / "outputs.csv";
  absl::StatusOr<OutputsCsvWriter> writer = OutputsCsvWriter::Open(path, TwoDetectors());
  ASSERT_TRUE(writer.ok());
  const std::vector<DetectorOutput> good(2);
  const std::vector<DetectorOutput> bad(1);
  writer->Append(0, good);
  writer->Append(5, bad);
  const absl::Status status = writer->Commit();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(status.message()),
            "outputs row 2 (time 5 ns): got 1 detector outputs, the header has 2");
  EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(OutputsCsvTest, OpenRefusesSpecsThatWouldNotReadBack) {
  const std::string path = dir_ / "outputs.csv";
  const auto message = [&](OutputColumnsSpec spec) {
    absl::StatusOr<OutputsCsvWriter> writer = OutputsCsvWriter::Open(path, std::move(spec));
    EXPECT_EQ(writer.status().code(), absl::StatusCode::kInvalidArgument);
    return std::string(writer.status().message());
  };
  EXPECT_EQ(message({{"a", "b"}, {{"x", "y"}}}), "outputs columns: 2 detector names but 1 flag name pairs");
  EXPECT_EQ(message({{"a"}, {{"x", ""}}}),
            "outputs columns: flag_names.second[0]: '' cannot be part of a CSV column name (empty, "
            "or holds ',', ';', a line break or edge spaces)");
  EXPECT_EQ(message({{"a,b"}, {{"x", "y"}}}),
            "outputs columns: detector_names[0]: 'a,b' cannot be part of a CSV column name (empty, "
            "or holds ',', ';', a line break or edge spaces)");
  EXPECT_EQ(message({{"a"}, {{"state", "y"}}}), "outputs columns: column 'a.state' would appear twice");
  EXPECT_EQ(message({{"a"}, {{"s1", "s2"}}}), "outputs columns: column 'a.s1' would appear twice");
  EXPECT_EQ(message({{"a", "a"}, {{"x", "y"}, {"x", "y"}}}),
            "outputs columns: column 'a.residual' would appear twice");
  EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(OutputsCsvTest, OpenInMissingDirectoryIsNotFound) {
  absl::StatusOr<OutputsCsvWriter> writer =
      OutputsCsvWriter::Open((dir_ / "missing" / "o.csv").string(), TwoDetectors());
  EXPECT_EQ(writer.status().code(), absl::StatusCode::kNotFound);
}

void ExpectParseError(const std::string& text, const std::string& message) {
  absl::StatusOr<OutputsTable> table = ParseOutputsCsv(text, "o.csv");
  ASSERT_FALSE(table.ok());
  EXPECT_EQ(table.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(table.status().message()), message);
}

TEST(ParseOutputsCsvTest, ReportsEachErrorWithFileLineAndField) {
  const std::string header = OutputsCsvWriter::HeaderLine({{"d"}, {{"up", "down"}}}) + "\n";
  const std::string good = "0,1,2,3,4,0,1,monitoring,none,5,6,7,0";
  ExpectParseError("", "o.csv:1:1: empty file: expected a header starting with time_ns");
  ExpectParseError("t,d.residual\n", "o.csv:1:1: first column must be time_ns, got 't'");
  ExpectParseError("time_ns,d.residual,d.delta\n",
                   "o.csv:1:3: expected time_ns then 12 columns per detector, got 3 columns");
  ExpectParseError("time_ns,d.res,d.delta,d.s1,d.s2,d.up,d.down,d.state,d.input_fault,d.estimate,"
                   "d.nis,d.covariance,d.delta_at_floor\n",
                   "o.csv:1:2: expected '<detector>.residual', got 'd.res'");
  ExpectParseError("time_ns,d.residual,d.delta,d.s1,d.s2,d.up,d.down,d.state,d.fault,d.estimate,"
                   "d.nis,d.covariance,d.delta_at_floor\n",
                   "o.csv:1:9: expected 'd.input_fault', got 'd.fault'");
  ExpectParseError("time_ns,d.residual,d.delta,d.s1,d.s2,e.up,d.down,d.state,d.input_fault,"
                   "d.estimate,d.nis,d.covariance,d.delta_at_floor\n",
                   "o.csv:1:6: expected 'd.<flag name>', got 'e.up'");
  ExpectParseError(header + good + ",8\n", "o.csv:2:14: expected 13 fields as in the header, got 14");
  ExpectParseError(header + "x" + good.substr(1) + "\n",
                   "o.csv:2:1: 'x' is not an integer number of nanoseconds");
  ExpectParseError(header + "0,1,2,3,4,0,1,monitoring,none,5,,7,0\n", "o.csv:2:11: '' is not a number");
  ExpectParseError(header + "0,1,2,3,4,0,2,monitoring,none,5,6,7,0\n", "o.csv:2:7: flag '2' is not 0 or 1");
  ExpectParseError(header + "0,1,2,3,4,0,1,watching,none,5,6,7,0\n",
                   "o.csv:2:8: 'watching' is not a detector state");
  ExpectParseError(header + "0,1,2,3,4,0,1,monitoring,broken,5,6,7,0\n",
                   "o.csv:2:9: 'broken' is not an input fault");
  ExpectParseError(header + "0,1,2,3,4,0,1,monitoring,none,5,6,7,x\n",
                   "o.csv:2:13: flag 'x' is not 0 or 1");
}

}  // namespace
}  // namespace hotfire::formats
