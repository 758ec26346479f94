// ParsedInput (clients/cli/parsed_input.h), `hotfire stream`'s batching, in process: when rows
// are due (a full batch at once; fewer once the oldest has waited max_delay), how long the input
// may be waited for, and the batches' columns (the configuration's channels by name, whatever
// the header's order). Times are given, never read from a clock.
#include "parsed_input.h"

#include <string>
#include <utility>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "hotfire/formats/run_config_json.h"

namespace hotfire::cli {
namespace {

using ::testing::HasSubstr;

RunConfig ReferenceConfig() {
  absl::StatusOr<RunConfig> config =
      formats::ReadRunConfigJson(std::string(HOTFIRE_SOURCE_DIR) + "/configs/reference_run.json");
  EXPECT_TRUE(config.ok()) << config.status();
  return *config;
}

ParsedInput Make(const RunConfig* config, int64_t batch, absl::Duration max_delay) {
  absl::StatusOr<formats::CsvRecordingParser> parser = formats::CsvRecordingParser::Create("stdin");
  EXPECT_TRUE(parser.ok());
  return ParsedInput(*std::move(parser), config, batch, max_delay);
}

// A header with the channels in another order than the configuration's, and an extra column.
constexpr char kHeader[] = "time_ns,t_out,extra,q,p_out,p_in,t_in\n";
std::string Row(int i) {
  // Channel c of row i holds 10 * i + c, c in the configuration's order (p_in 0 ... t_out 4).
  const auto v = [i](int c) { return std::to_string(10 * i + c); };
  return std::to_string(i * 1'000'000) + "," + v(4) + ",99," + v(2) + "," + v(1) + "," + v(0) + "," + v(3) + "\n";
}

const absl::Time kT0 = absl::FromUnixSeconds(1'000'000);

TEST(ParsedInputTest, AFullBatchIsDueAtOnce) {
  const RunConfig config = ReferenceConfig();
  ParsedInput input = Make(&config, 3, absl::Milliseconds(20));
  ASSERT_TRUE(input.Feed(std::string(kHeader) + Row(0) + Row(1), kT0).ok());
  EXPECT_FALSE(input.Due(kT0));
  ASSERT_TRUE(input.Feed(Row(2), kT0).ok());
  EXPECT_TRUE(input.Due(kT0));
}

TEST(ParsedInputTest, FewerRowsAreDueOnceTheOldestHasWaitedMaxDelay) {
  const RunConfig config = ReferenceConfig();
  ParsedInput input = Make(&config, 50, absl::Milliseconds(20));
  EXPECT_EQ(input.WaitAllowed(kT0), absl::InfiniteDuration());  // nothing held: wait for input
  ASSERT_TRUE(input.Feed(std::string(kHeader) + Row(0), kT0).ok());
  // A second row 15 ms later does not restart the clock: it runs from the oldest row.
  ASSERT_TRUE(input.Feed(Row(1), kT0 + absl::Milliseconds(15)).ok());
  EXPECT_EQ(input.WaitAllowed(kT0 + absl::Milliseconds(15)), absl::Milliseconds(5));
  EXPECT_FALSE(input.Due(kT0 + absl::Milliseconds(19)));
  EXPECT_TRUE(input.Due(kT0 + absl::Milliseconds(20)));
  EXPECT_EQ(input.WaitAllowed(kT0 + absl::Milliseconds(30)), absl::ZeroDuration());
  absl::StatusOr<std::vector<v1::SampleBatch>> batches = input.TakeBatches();
  ASSERT_TRUE(batches.ok());
  ASSERT_EQ(batches->size(), 1u);
  EXPECT_EQ((*batches)[0].t_ns_size(), 2);
  // Taken: the clock stops until the next row.
  EXPECT_FALSE(input.Due(kT0 + absl::Seconds(10)));
  ASSERT_TRUE(input.Feed(Row(2), kT0 + absl::Seconds(10)).ok());
  EXPECT_FALSE(input.Due(kT0 + absl::Seconds(10) + absl::Milliseconds(19)));
  EXPECT_TRUE(input.Due(kT0 + absl::Seconds(10) + absl::Milliseconds(20)));
}

TEST(ParsedInputTest, BatchesHoldTheConfigurationsChannelsInItsOrderCutAtBatchSamples) {
  const RunConfig config = ReferenceConfig();
  ParsedInput input = Make(&config, 2, absl::Milliseconds(20));
  std::string text = kHeader;
  for (int i = 0; i < 5; ++i) text += Row(i);
  ASSERT_TRUE(input.Feed(text, kT0).ok());
  absl::StatusOr<std::vector<v1::SampleBatch>> batches = input.TakeBatches();
  ASSERT_TRUE(batches.ok()) << batches.status();
  ASSERT_EQ(batches->size(), 3u);  // 2 + 2 + 1
  EXPECT_EQ((*batches)[2].t_ns_size(), 1);
  EXPECT_EQ((*batches)[2].t_ns(0), 4'000'000);
  const char* names[] = {"p_in", "p_out", "q", "t_in", "t_out"};
  for (int b = 0; b < 3; ++b) {
    const v1::SampleBatch& batch = (*batches)[b];
    ASSERT_EQ(batch.columns_size(), 5);
    for (int c = 0; c < 5; ++c) {
      EXPECT_EQ(batch.columns(c).channel(), names[c]);
      for (int k = 0; k < batch.t_ns_size(); ++k) {
        const int i = 2 * b + k;
        EXPECT_EQ(batch.columns(c).values(k), 10.0 * i + c) << "batch " << b << " channel " << names[c];
      }
    }
  }
  EXPECT_EQ(input.pending(), 0);
}

TEST(ParsedInputTest, AConfiguredChannelMissingFromTheHeaderIsNamed) {
  const RunConfig config = ReferenceConfig();
  ParsedInput input = Make(&config, 50, absl::Milliseconds(20));
  ASSERT_TRUE(input.Feed("time_ns,p_in,p_out,q,t_in\n0,1,2,3,4\n", kT0).ok());
  absl::StatusOr<std::vector<v1::SampleBatch>> batches = input.TakeBatches();
  ASSERT_FALSE(batches.ok());
  EXPECT_EQ(batches.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(batches.status().message(),
              HasSubstr("the recording has no column 't_out' for channels[4] of the configuration"));
}

}  // namespace
}  // namespace hotfire::cli
