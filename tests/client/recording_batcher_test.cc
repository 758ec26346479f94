#include "hotfire/client/recording_batcher.h"

#include <cstdint>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hotfire/formats/recording_csv.h"
#include "hotfire/formats/run_config_json.h"

namespace hotfire::client {
namespace {

// 3 recorded columns; the configuration uses two of them, in another order.
Recording MakeRecording(int64_t n) {
  Recording r;
  r.channel_names = {"x", "p_in", "q"};
  r.columns.resize(3);
  for (int64_t i = 0; i < n; ++i) {
    r.time_ns.push_back(1'000'000 * i + 7);
    r.columns[0].push_back(-1.0 * i);
    r.columns[1].push_back(1e5 + i);
    r.columns[2].push_back(0.25 * i);
  }
  return r;
}

RunConfig MakeConfig() {
  RunConfig c;
  c.channels = {{.name = "q", .unit = "kg/s"}, {.name = "p_in", .unit = "Pa"}};
  return c;
}

class RecordingBatcherTest : public ::testing::TestWithParam<std::pair<int64_t, int64_t>> {};

TEST_P(RecordingBatcherTest, BatchesConcatenateToTheRecordingInTheConfigurationsChannels) {
  const auto [samples, batch_samples] = GetParam();
  const Recording recording = MakeRecording(samples);
  absl::StatusOr<RecordingBatcher> batcher = RecordingBatcher::Create(recording, MakeConfig(), batch_samples);
  ASSERT_TRUE(batcher.ok()) << batcher.status();
  EXPECT_EQ(batcher->batch_count(), (samples + batch_samples - 1) / batch_samples);
  int64_t i = 0;
  for (int64_t b = 0; b < batcher->batch_count(); ++b) {
    const v1::SampleBatch batch = batcher->Batch(b);
    EXPECT_EQ(batcher->first_sample(b), i);
    EXPECT_EQ(batcher->size(b), batch.t_ns_size());
    EXPECT_EQ(batch.first_sequence(), 0) << "sequence numbers are the streamer's";
    const int64_t expected_size = std::min(batch_samples, samples - i);
    ASSERT_EQ(batch.t_ns_size(), expected_size);
    ASSERT_EQ(batch.columns_size(), 2);
    EXPECT_EQ(batch.columns(0).channel(), "q");
    EXPECT_EQ(batch.columns(1).channel(), "p_in");
    EXPECT_EQ(batcher->last_time_ns(b), recording.time_ns[i + expected_size - 1]);
    for (int k = 0; k < batch.t_ns_size(); ++k, ++i) {
      EXPECT_EQ(batch.t_ns(k), recording.time_ns[i]);
      EXPECT_EQ(batch.columns(0).values(k), recording.columns[2][i]);
      EXPECT_EQ(batch.columns(1).values(k), recording.columns[1][i]);
    }
  }
  EXPECT_EQ(i, samples);
}

INSTANTIATE_TEST_SUITE_P(Sizes, RecordingBatcherTest,
                         ::testing::Values(std::pair<int64_t, int64_t>{1, 1}, std::pair<int64_t, int64_t>{10, 1},
                                           std::pair<int64_t, int64_t>{10, 3}, std::pair<int64_t, int64_t>{10, 10},
                                           std::pair<int64_t, int64_t>{10, 50}, std::pair<int64_t, int64_t>{1000, 50},
                                           std::pair<int64_t, int64_t>{1001, 50}, std::pair<int64_t, int64_t>{0, 7}));

TEST(RecordingBatcherCreateTest, BatchSamplesBelowOneIsInvalidArgument) {
  const Recording recording = MakeRecording(3);
  const absl::Status s = RecordingBatcher::Create(recording, MakeConfig(), 0).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(), "batch_samples: must be >= 1, got 0");
}

TEST(RecordingBatcherCreateTest, AConfiguredChannelWithoutAColumnIsNamed) {
  const Recording recording = MakeRecording(3);
  RunConfig config = MakeConfig();
  config.channels.push_back({.name = "p_out", .unit = "Pa"});
  const absl::Status s = RecordingBatcher::Create(recording, config, 5).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("no column 'p_out' for channels[2]"), absl::string_view::npos) << s;
  EXPECT_NE(s.message().find("x, p_in, q"), absl::string_view::npos) << s;
}

TEST(RecordingBatcherCreateTest, TheReferenceRunCutsIntoFullBatches) {
  absl::StatusOr<Recording> recording =
      formats::ReadRecordingCsv(std::string(HOTFIRE_SOURCE_DIR) + "/tests/data/reference_run/recording.csv");
  ASSERT_TRUE(recording.ok()) << recording.status();
  absl::StatusOr<RunConfig> config =
      formats::ReadRunConfigJson(std::string(HOTFIRE_SOURCE_DIR) + "/configs/reference_run.json");
  ASSERT_TRUE(config.ok()) << config.status();
  absl::StatusOr<RecordingBatcher> batcher = RecordingBatcher::Create(*recording, *config, 50);
  ASSERT_TRUE(batcher.ok()) << batcher.status();
  EXPECT_EQ(batcher->samples(), 60'000);
  EXPECT_EQ(batcher->batch_count(), 1'200);
  EXPECT_EQ(batcher->Batch(1'199).columns_size(), static_cast<int>(config->channels.size()));
}

}  // namespace
}  // namespace hotfire::client
