// The default ScenarioOptions are still the committed reference run (tests/data/reference_run/,
// made by the defaults before the blockage, drift and noise burst existed): every sample of every
// channel, the truth and the labels, compared exactly. The CSVs hold each double in shortest
// round-trip form, so strtod gives back the very bits; the CLI test compares the files' bytes.
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "gtest/gtest.h"
#include "hotfire/labels.h"
#include "hotfire/sim/scenario.h"

namespace hotfire::sim {
namespace {

const std::string kDir = std::string(HOTFIRE_SOURCE_DIR) + "/tests/data/reference_run/";

std::vector<std::vector<std::string>> ReadCells(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    rows.push_back(cells);
  }
  return rows;
}

class ReferenceRunPinTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { run_ = new SimulatedRun(*Simulate(ScenarioOptions{})); }
  static void TearDownTestSuite() { delete run_; }
  static SimulatedRun* run_;
};
SimulatedRun* ReferenceRunPinTest::run_ = nullptr;

void ExpectColumnsEqual(const std::string& path, const std::vector<int64_t>& time_ns,
                        const std::vector<const std::vector<double>*>& columns) {
  const std::vector<std::vector<std::string>> rows = ReadCells(path);
  ASSERT_EQ(rows.size(), time_ns.size() + 1) << path;
  for (size_t i = 0; i < time_ns.size(); ++i) {
    const std::vector<std::string>& cells = rows[i + 1];
    ASSERT_EQ(cells.size(), columns.size() + 1) << path << ":" << i + 2;
    ASSERT_EQ(std::strtoll(cells[0].c_str(), nullptr, 10), time_ns[i]) << path << ":" << i + 2;
    for (size_t c = 0; c < columns.size(); ++c) {
      ASSERT_EQ(std::strtod(cells[c + 1].c_str(), nullptr), (*columns[c])[i])
          << path << ":" << i + 2 << " column " << c + 1;
    }
  }
}

TEST_F(ReferenceRunPinTest, DefaultsReproduceTheCommittedRecordingBitForBit) {
  const auto& c = run_->recording.columns;
  ExpectColumnsEqual(kDir + "recording.csv", run_->recording.time_ns, {&c[0], &c[1], &c[2], &c[3], &c[4]});
}

TEST_F(ReferenceRunPinTest, DefaultsReproduceTheCommittedTruthBitForBit) {
  ExpectColumnsEqual(kDir + "truth.csv", run_->recording.time_ns,
                     {&run_->true_leak_kg_s, &run_->true_c, &run_->true_p2});
}

TEST_F(ReferenceRunPinTest, DefaultsReproduceTheCommittedLabels) {
  const std::vector<std::vector<std::string>> rows = ReadCells(kDir + "labels.csv");
  ASSERT_EQ(rows.size(), run_->labels.size() + 1);
  for (size_t k = 0; k < run_->labels.size(); ++k) {
    const LabelInterval& l = run_->labels[k];
    EXPECT_EQ(rows[k + 1], (std::vector<std::string>{std::to_string(l.start_ns), std::to_string(l.end_ns),
                                                     std::string(LabelKindName(l.kind)), l.name}));
  }
}

}  // namespace
}  // namespace hotfire::sim
