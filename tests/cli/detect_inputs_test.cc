// `hotfire detect` on the inputs benches have (issue 15), as a real process: datetimes in a time
// zone, a header-only recording, a configuration whose windows would not fit, outputs of an
// earlier run after a failure, and the streamed outputs against the whole-recording path.
#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "absl/strings/match.h"
#include "hotfire/formats/outputs_csv.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/formats/run_config_json.h"
#include "hotfire/run_monitor.h"
#include "support/command_result.h"
#include "support/scratch_dir_test.h"

namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

const std::string kCli = HOTFIRE_CLI_PATH;
const std::string kSource = HOTFIRE_SOURCE_DIR;
const std::string kReferenceRecording = kSource + "/tests/data/reference_run/recording.csv";
const std::string kReferenceConfig = kSource + "/configs/reference_run.json";

using hotfire::testing::ReadFile;
using Result = hotfire::testing::CommandResult;

class DetectInputsTest : public hotfire::testing::ScratchDirTest {
 protected:
  DetectInputsTest() : ScratchDirTest("hotfire_detect_inputs_") {}
  Result Run(const std::string& args) const { return Shell(kCli + " " + args); }
  Result Detect(const std::string& recording, const std::string& config, const std::string& out,
                const std::string& more = "") {
    return Run("detect --quiet --recording " + recording + " --config " + config + " --out_dir " + out + " " + more);
  }
  // The first `rows` samples of the reference run with their time column rewritten by `time`.
  std::string ReferencePrefix(int rows, const std::string& time_header, std::string (*time)(int64_t ns)) {
    std::ifstream reference(kReferenceRecording);
    std::string line, out;
    std::getline(reference, line);
    out = time_header + line.substr(line.find(',')) + "\n";
    for (int i = 0; i < rows && std::getline(reference, line); ++i) {
      const size_t comma = line.find(',');
      out += time(std::stoll(line.substr(0, comma))) + line.substr(comma) + "\n";
    }
    return out;
  }
};

// The reference run's time_ns (whole milliseconds from 0) as local time in Paris on 2024-01-15
// from 10:00:00, "YYYY-MM-DD HH:MM:SS.mmm" plus `suffix`.
std::string ParisWinter(int64_t ns, const char* suffix) {
  const int64_t ms = ns / 1'000'000;
  char text[64];
  std::snprintf(text, sizeof(text), "2024-01-15 10:%02lld:%02lld.%03lld%s", static_cast<long long>(ms / 60000),
                static_cast<long long>(ms / 1000 % 60), static_cast<long long>(ms % 1000), suffix);
  return text;
}

TEST_F(DetectInputsTest, StreamedOutputsAreTheWholeRecordingPathsByteForByte) {
  const Result r = Detect(kReferenceRecording, kReferenceConfig, (dir_ / "out").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // The trusted path detect took before it streamed: the whole recording, one RunMonitor, the
  // outputs writer.
  absl::StatusOr<hotfire::Recording> recording = hotfire::formats::ReadRecordingCsv(kReferenceRecording);
  absl::StatusOr<hotfire::RunConfig> config = hotfire::formats::ReadRunConfigJson(kReferenceConfig);
  ASSERT_TRUE(recording.ok() && config.ok());
  absl::StatusOr<hotfire::RunMonitor> monitor = hotfire::RunMonitor::Create(*config);
  ASSERT_TRUE(monitor.ok());
  hotfire::formats::OutputColumnsSpec spec;
  for (int d = 0; d < monitor->detector_count(); ++d) {
    spec.detector_names.push_back(monitor->detector(d).name());
    spec.flag_names.emplace_back(monitor->detector(d).flag_names().s1, monitor->detector(d).flag_names().s2);
  }
  absl::StatusOr<hotfire::formats::OutputsCsvWriter> writer =
      hotfire::formats::OutputsCsvWriter::Open((dir_ / "expected.csv").string(), spec);
  ASSERT_TRUE(writer.ok());
  std::vector<hotfire::DetectorOutput> outputs(monitor->detector_count());
  std::vector<hotfire::AlarmEvent> events;
  std::vector<double> raw(config->channels.size());
  for (int64_t i = 0; i < recording->size(); ++i) {
    for (size_t c = 0; c < raw.size(); ++c) raw[c] = recording->columns[recording->ChannelIndex(config->channels[c].name)][i];
    monitor->Step(recording->time_ns[i], raw, outputs, &events);
    writer->Append(recording->time_ns[i], outputs);
  }
  ASSERT_TRUE(writer->Commit().ok());
  EXPECT_EQ(ReadFile(dir_ / "out" / "outputs.csv"), ReadFile(dir_ / "expected.csv"));
  // What detect wrote on main before streaming (its first lines; 16 episodes in all).
  const std::string episodes = ReadFile(dir_ / "out" / "episodes.csv");
  EXPECT_EQ(episodes.substr(0, episodes.find("p_out_cusum,s1,p_out_above_reference,39556000000")),
            "detector,direction,flag,start_ns,end_ns\n"
            "p_out_cusum,s2,p_out_below_reference,37363000000,38666000000\n"
            "rls_c,s2,flow_coefficient_low,37682000000,37682000000\n"
            "rls_c,s2,flow_coefficient_low,37774000000,37820000000\n");
  EXPECT_EQ(std::count(episodes.begin(), episodes.end(), '\n'), 17);
  EXPECT_TRUE(absl::EndsWith(episodes, "p_out_cusum,s1,p_out_above_reference,48456000000,49389000000\n"));
}

TEST_F(DetectInputsTest, LocalTimesInAZoneGiveTheSameOutputsAsTheirOffsets) {
  const std::string naive = Write("naive.csv", ReferencePrefix(300, "datetime", [](int64_t ns) {
    return ParisWinter(ns, "");
  }));
  const std::string offset = Write("offset.csv", ReferencePrefix(300, "datetime", [](int64_t ns) {
    return ParisWinter(ns, "+01:00");
  }));
  ASSERT_EQ(Detect(naive, kReferenceConfig, (dir_ / "naive").string(), "--timezone Europe/Paris").exit_code, 0);
  const Result r = Detect(offset, kReferenceConfig, (dir_ / "offset").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, Not(HasSubstr("read as UTC")));
  const std::string outputs = ReadFile(dir_ / "naive" / "outputs.csv");
  EXPECT_EQ(outputs, ReadFile(dir_ / "offset" / "outputs.csv"));
  // 2024-01-15 10:00:00 in Paris (CET, UTC+1) is 09:00:00 UTC: day 19737 since the epoch
  // (19723 days to 2024-01-01, + 14), 19737 * 86400 + 9 * 3600 = 1705309200 s.
  const size_t first_row = outputs.find('\n') + 1;
  EXPECT_EQ(outputs.substr(first_row, outputs.find(',', first_row) - first_row), "1705309200000000000");
}

TEST_F(DetectInputsTest, LocalTimesWithoutAZoneAreUtcWithOneWarning) {
  const std::string naive = Write("naive.csv", ReferencePrefix(50, "datetime", [](int64_t ns) {
    return ParisWinter(ns, "");
  }));
  const Result r = Detect(naive, kReferenceConfig, dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string warning = "warning: " + naive + ":2: times without a UTC offset are read as UTC";
  EXPECT_THAT(r.err, HasSubstr(warning + "; if they are local time, give their zone (--timezone"));
  EXPECT_EQ(r.err.find(warning), r.err.rfind(warning));  // once
  const Result bad = Detect(naive, kReferenceConfig, dir_.string(), "--timezone Mars/Olympus");
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.err, HasSubstr("unknown time zone 'Mars/Olympus'"));
}

TEST_F(DetectInputsTest, AHeaderOnlyRecordingIsAnErrorNamingTheFile) {
  const std::string empty = Write("empty.csv", "time_ns,p_in,p_out,q,t_in,t_out\r\n");
  fs::create_directories(dir_ / "out");
  const Result r = Detect(empty, kReferenceConfig, (dir_ / "out").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("hotfire detect: " + empty + ": no samples: the recording has a header (line 1) but no "
                               "data line"));
  EXPECT_TRUE(fs::is_empty(dir_ / "out"));
}

TEST_F(DetectInputsTest, AFailedRunRemovesTheOutputsOfAnEarlierOne) {
  const std::string out = (dir_ / "out").string();
  ASSERT_EQ(Detect(kReferenceRecording, kReferenceConfig, out).exit_code, 0);
  ASSERT_TRUE(fs::exists(dir_ / "out" / "outputs.csv") && fs::exists(dir_ / "out" / "episodes.csv"));
  const std::string bad = Write("bad.csv", "time_ns,p_in,p_out,q,t_in,t_out\n0,6000000,5000000,3.5,290,291\n"
                                           "1000000,6000000,abc,3.5,290,291\n");
  const Result r = Detect(bad, kReferenceConfig, out);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr(bad + ":3:3: 'abc' is not a number"));
  EXPECT_THAT(r.err, HasSubstr("removed " + out + "/outputs.csv of an earlier run"));
  EXPECT_THAT(r.err, HasSubstr("removed " + out + "/episodes.csv of an earlier run"));
  EXPECT_TRUE(fs::is_empty(dir_ / "out"));
  // Nothing to remove: nothing said.
  const Result again = Detect(bad, kReferenceConfig, out);
  EXPECT_EQ(again.exit_code, 1);
  EXPECT_THAT(again.err, Not(HasSubstr("removed")));
}

TEST_F(DetectInputsTest, EpisodesAloneRemoveAnEarlierRunsOutputsBesideThem) {
  const std::string out = (dir_ / "out").string();
  ASSERT_EQ(Detect(kReferenceRecording, kReferenceConfig, out).exit_code, 0);
  const Result r = Detect(kReferenceRecording, kReferenceConfig, out, "--outputs none");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "out" / "outputs.csv"));
  EXPECT_TRUE(fs::exists(dir_ / "out" / "episodes.csv"));
}

TEST_F(DetectInputsTest, WindowsThatWouldNotFitAreRefusedNamingTheDetectorAndField) {
  std::string config = ReadFile(kReferenceConfig);
  const std::string theta = R"("theta": {"samples": 500})";
  ASSERT_NE(config.find(theta), std::string::npos);  // rls_c's, the first
  config.replace(config.find(theta), theta.size(), R"("theta": {"samples": 10000000})");
  const std::string path = Write("big_theta.json", config);
  const Result r = Detect(kReferenceRecording, path, dir_.string(), "--max_window_memory_mb 10");
  EXPECT_EQ(r.exit_code, 1);
  // By hand, 8 bytes a sample: rls_c theta 10^7 (80 000 000 B) and reference 500, ekf_p_out
  // theta 500 and its default reference 1000, p_out_cusum's reference 1 s at 1 kHz (its delta is
  // fixed: no window) = 80 024 000 B = 76.3 MiB; the largest 80 000 000 B = 76.3 MiB.
  EXPECT_EQ(r.err, "hotfire detect: " + path + ": the detectors' windows would hold about 76.3 MiB, over the limit "
                   "of 10.0 MiB (--max_window_memory_mb); the largest is detectors[0].delta.theta of detector "
                   "'rls_c', 10000000 samples (76.3 MiB at 8 bytes a sample): shorten it, or raise the limit\n");
  EXPECT_FALSE(fs::exists(dir_ / "outputs.csv"));
}

TEST_F(DetectInputsTest, ConfigCheckRefusesWhatDetectWouldRefuseByDefault) {
  // 16 detectors with theta = 10^7: 16 * (10^7 + 1000 reference) * 8 bytes = 1220.8 MiB > 1 GiB.
  std::string detectors;
  for (int i = 0; i < 16; ++i) {
    detectors += std::string(i == 0 ? "" : ",") + R"({"name": "d)" + std::to_string(i) +
                 R"(", "signal": {"channel": "p"}, "delta": {"theta": {"samples": 10000000}}})";
  }
  const std::string path = Write("sixteen.json", R"({"run_id": "r", "sample_rate_hz": 1000, "channels": )"
                                                 R"([{"name": "p", "unit": "Pa"}], "detectors": [)" +
                                                     detectors + "]}");
  const Result r = Run("config check " + path);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr(path + ": the detectors' windows would hold about 1220.8 MiB, over the limit of 1024.0 "
                                      "MiB (hotfire detect's --max_window_memory_mb); the largest is "
                                      "detectors[0].delta.theta of detector 'd0'"));
  const Result detect = Detect(kReferenceRecording, path, dir_.string());
  EXPECT_EQ(detect.exit_code, 1);
  EXPECT_THAT(detect.err, HasSubstr("over the limit of 1024.0 MiB (--max_window_memory_mb)"));
}

}  // namespace
