#include "hotfire/protocol/batch_shape.h"

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "gtest/gtest.h"

namespace hotfire::protocol {
namespace {

// The session of these tests: three channels, at most 50 samples a batch.
BatchShape ThreeChannels(int32_t max_batch_samples = 50) {
  absl::StatusOr<BatchShape> shape = BatchShape::Create({"p_in", "p_out", "q"}, max_batch_samples);
  EXPECT_TRUE(shape.ok()) << shape.status();
  return *std::move(shape);
}

struct Col {
  std::string channel;
  int values;
};

// A batch of `samples` times (0, 1, ...) and the columns given, each with `values` values.
v1::SampleBatch Batch(int samples, const std::vector<Col>& columns) {
  v1::SampleBatch batch;
  for (int i = 0; i < samples; ++i) batch.add_t_ns(i);
  for (const Col& c : columns) {
    v1::Column& column = *batch.add_columns();
    column.set_channel(c.channel);
    for (int i = 0; i < c.values; ++i) column.add_values(0.5 * i);
  }
  return batch;
}

TEST(BatchShapeTest, CreateRefusesANegativeLimitAnEmptyNameAndAChannelTwice) {
  const absl::Status negative = BatchShape::Create({"a"}, -1).status();
  EXPECT_EQ(negative.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(negative.message(), "max_batch_samples: must be >= 0, got -1");
  const absl::Status empty = BatchShape::Create({"a", ""}, 10).status();
  EXPECT_EQ(empty.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(empty.message(), "channels[1]: empty name");
  const absl::Status twice = BatchShape::Create({"p_in", "q", "p_in"}, 10).status();
  EXPECT_EQ(twice.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(twice.message(), "channels[2]: 'p_in' is also channels[0]");
  // No channels is a shape (every batch then has no columns); the engine refuses such a run.
  EXPECT_TRUE(BatchShape::Create({}, 0).ok());
}

TEST(BatchShapeTest, SizeIsOneToMaxBatchSamples) {
  const BatchShape shape = ThreeChannels(50);
  const std::optional<BatchProblem> empty = shape.CheckSize(Batch(0, {}));
  ASSERT_TRUE(empty.has_value());
  EXPECT_EQ(empty->reason, v1::BatchRejected::REASON_EMPTY);
  EXPECT_EQ(empty->message, "batch: no samples (t_ns is empty)");
  EXPECT_FALSE(shape.CheckSize(Batch(1, {})).has_value());
  EXPECT_FALSE(shape.CheckSize(Batch(50, {})).has_value());
  const std::optional<BatchProblem> large = shape.CheckSize(Batch(51, {}));
  ASSERT_TRUE(large.has_value());
  EXPECT_EQ(large->reason, v1::BatchRejected::REASON_TOO_LARGE);
  EXPECT_EQ(large->message, "batch: 51 samples exceeds the limit of 50 (max_batch_samples)");
}

TEST(BatchShapeTest, AZeroLimitIsNoLimit) {
  EXPECT_FALSE(ThreeChannels(0).CheckSize(Batch(20'000, {})).has_value());
  EXPECT_EQ(ThreeChannels(0).CheckSize(Batch(0, {}))->reason, v1::BatchRejected::REASON_EMPTY);
}

TEST(BatchShapeTest, ColumnsInAnyOrderMapEachChannelToItsColumn) {
  const BatchShape shape = ThreeChannels();
  std::vector<int> column_of_channel(3, 99);
  EXPECT_FALSE(shape.CheckColumns(Batch(4, {{"q", 4}, {"p_in", 4}, {"p_out", 4}}), column_of_channel).has_value());
  EXPECT_EQ(column_of_channel, (std::vector<int>{1, 2, 0}));  // p_in in columns[1], p_out [2], q [0]
  EXPECT_FALSE(shape.CheckColumns(Batch(1, {{"p_in", 1}, {"p_out", 1}, {"q", 1}}), column_of_channel).has_value());
  EXPECT_EQ(column_of_channel, (std::vector<int>{0, 1, 2}));
}

struct ColumnCase {
  std::string test_name;
  int samples;
  std::vector<Col> columns;
  v1::BatchRejected::Reason reason;
  std::string message;
};

class BatchShapeColumnsTest : public ::testing::TestWithParam<ColumnCase> {};

TEST_P(BatchShapeColumnsTest, NamesTheFirstBrokenRuleAndWhere) {
  const ColumnCase& c = GetParam();
  std::vector<int> column_of_channel(3);
  const std::optional<BatchProblem> problem = ThreeChannels().CheckColumns(Batch(c.samples, c.columns), column_of_channel);
  ASSERT_TRUE(problem.has_value());
  EXPECT_EQ(problem->reason, c.reason);
  EXPECT_EQ(problem->message, c.message);
}

// The messages are docs/service.md's, typed from it.
INSTANTIATE_TEST_SUITE_P(
    Cases, BatchShapeColumnsTest,
    ::testing::Values(
        ColumnCase{"UnknownChannel", 3, {{"p_in", 3}, {"vibration", 3}, {"p_out", 3}, {"q", 3}},
                   v1::BatchRejected::REASON_UNKNOWN_CHANNEL, "columns[1]: 'vibration' is not a channel of the run"},
        ColumnCase{"ChannelNamesAreCaseSensitive", 3, {{"P_IN", 3}}, v1::BatchRejected::REASON_UNKNOWN_CHANNEL,
                   "columns[0]: 'P_IN' is not a channel of the run"},
        ColumnCase{"EmptyChannelName", 3, {{"", 3}}, v1::BatchRejected::REASON_UNKNOWN_CHANNEL,
                   "columns[0]: '' is not a channel of the run"},
        ColumnCase{"Duplicate", 3, {{"p_in", 3}, {"q", 3}, {"p_out", 3}, {"p_in", 3}},
                   v1::BatchRejected::REASON_DUPLICATE_CHANNEL, "columns[3]: channel 'p_in' already in columns[0]"},
        ColumnCase{"RaggedShort", 300, {{"p_in", 300}, {"p_out", 299}, {"q", 300}}, v1::BatchRejected::REASON_RAGGED,
                   "columns[1] ('p_out'): 299 values, t_ns has 300"},
        ColumnCase{"RaggedLong", 2, {{"p_in", 3}}, v1::BatchRejected::REASON_RAGGED,
                   "columns[0] ('p_in'): 3 values, t_ns has 2"},
        ColumnCase{"Missing", 3, {{"p_in", 3}, {"p_out", 3}}, v1::BatchRejected::REASON_MISSING_CHANNEL,
                   "channel 'q' (channels[2]) has no column"},
        ColumnCase{"NoColumns", 3, {}, v1::BatchRejected::REASON_MISSING_CHANNEL,
                   "channel 'p_in' (channels[0]) has no column"},
        // Column by column, in order: the first column's problem wins over a later one's, and
        // any column's over a missing channel.
        ColumnCase{"RaggedBeforeALaterUnknown", 3, {{"q", 2}, {"vibration", 3}}, v1::BatchRejected::REASON_RAGGED,
                   "columns[0] ('q'): 2 values, t_ns has 3"},
        ColumnCase{"UnknownBeforeMissing", 3, {{"p_in", 3}, {"x", 3}}, v1::BatchRejected::REASON_UNKNOWN_CHANNEL,
                   "columns[1]: 'x' is not a channel of the run"},
        ColumnCase{"DuplicateBeforeItsRaggedness", 3, {{"q", 3}, {"q", 1}}, v1::BatchRejected::REASON_DUPLICATE_CHANNEL,
                   "columns[1]: channel 'q' already in columns[0]"}),
    [](const auto& info) { return info.param.test_name; });

TEST(BatchShapeTest, AnUnknownChannelsLongNameIsCutInTheMessage) {
  const std::string name(1000, 'v');
  std::vector<int> column_of_channel(3);
  const std::optional<BatchProblem> problem = ThreeChannels().CheckColumns(Batch(1, {{name, 1}}), column_of_channel);
  ASSERT_TRUE(problem.has_value());
  EXPECT_EQ(problem->message, "columns[0]: '" + std::string(256, 'v') + "...' is not a channel of the run");
}

// Check is CheckSize, then CheckColumns: a client has no sequence numbers to check between them.
TEST(BatchShapeTest, CheckReportsTheSizeBeforeTheColumns) {
  const BatchShape shape = ThreeChannels(2);
  std::vector<int> column_of_channel(3);
  EXPECT_EQ(shape.Check(Batch(0, {{"x", 1}}), column_of_channel)->reason, v1::BatchRejected::REASON_EMPTY);
  EXPECT_EQ(shape.Check(Batch(3, {{"x", 1}}), column_of_channel)->reason, v1::BatchRejected::REASON_TOO_LARGE);
  EXPECT_EQ(shape.Check(Batch(2, {{"x", 1}}), column_of_channel)->reason, v1::BatchRejected::REASON_UNKNOWN_CHANNEL);
  EXPECT_FALSE(shape.Check(Batch(2, {{"q", 2}, {"p_out", 2}, {"p_in", 2}}), column_of_channel).has_value());
  EXPECT_EQ(column_of_channel, (std::vector<int>{2, 1, 0}));
}

}  // namespace
}  // namespace hotfire::protocol
