// RunHistory: what a kept run holds since T0, counted 8 bytes a time and a value, and its bound.
#include "hotfire/client/run_history.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace hotfire::client {
namespace {

using ::testing::HasSubstr;

// `samples` samples of `channels` channels from sequence `first`.
v1::SampleBatch Batch(int64_t first, int samples, int channels) {
  v1::SampleBatch batch;
  batch.set_first_sequence(first);
  for (int i = 0; i < samples; ++i) batch.add_t_ns((first + i) * 1'000'000);
  for (int c = 0; c < channels; ++c) {
    v1::Column& column = *batch.add_columns();
    column.set_channel("c" + std::to_string(c));
    for (int i = 0; i < samples; ++i) column.add_values(c + 0.5 * i);
  }
  return batch;
}

TEST(RunHistoryTest, CountsEightBytesForEveryTimeAndEveryValue) {
  // 50 samples of 5 channels: 50 times and 250 values, 300 numbers of 8 bytes.
  EXPECT_EQ(RunHistory::BytesOf(Batch(0, 50, 5)), 2400);
  EXPECT_EQ(RunHistory::BytesOf(Batch(0, 1, 0)), 8);
}

TEST(RunHistoryTest, KeepsBatchesInOrderWithTheirSequencesAndArmings) {
  absl::StatusOr<RunHistory> history = RunHistory::Create(1 << 20);
  ASSERT_TRUE(history.ok());
  ASSERT_TRUE(history->Append(Batch(0, 50, 5)).ok());
  history->AddArming(50, "rls_c", false);
  ASSERT_TRUE(history->Append(Batch(50, 7, 5)).ok());
  ASSERT_EQ(history->batches().size(), 2u);
  EXPECT_EQ(history->batches()[1].first_sequence(), 50);
  EXPECT_EQ(history->batches()[1].t_ns(6), 56'000'000);
  EXPECT_EQ(history->samples(), 57);
  EXPECT_EQ(history->bytes(), 57 * 6 * 8);
  ASSERT_EQ(history->armings().size(), 1u);
  EXPECT_EQ(history->armings()[0].position, 50);
  EXPECT_EQ(history->armings()[0].detector, "rls_c");
  EXPECT_FALSE(history->armings()[0].armed);
}

TEST(RunHistoryTest, ABatchPastTheLimitIsRefusedWholeAndWhatWasKeptStays) {
  // Room for exactly two batches of 50 samples x (1 + 5) numbers: 4800 bytes.
  absl::StatusOr<RunHistory> history = RunHistory::Create(4800);
  ASSERT_TRUE(history.ok());
  ASSERT_TRUE(history->Append(Batch(0, 50, 5)).ok());
  ASSERT_TRUE(history->Append(Batch(50, 50, 5)).ok());  // exactly at the limit
  const absl::Status refused = history->Append(Batch(100, 1, 5));
  EXPECT_EQ(refused.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(refused.message(),
            "keep the run: the batch at sequence 100 (1 samples) would take the samples kept since T0 to 0.0 MiB, "
            "over the limit of 0.0 MiB (100 samples kept); it was not sent. Raise the limit (--keep_run_max_mb) for "
            "runs this long, or stream without keeping the run");
  EXPECT_EQ(history->samples(), 100);
  EXPECT_EQ(history->bytes(), 4800);
  EXPECT_EQ(history->batches().size(), 2u);
}

TEST(RunHistoryTest, TheMessageSaysMebibytes) {
  absl::StatusOr<RunHistory> history = RunHistory::Create(int64_t{3} << 20);  // 3 MiB
  ASSERT_TRUE(history.ok());
  // 131072 samples of 2 channels: 3 x 8 x 131072 = 3 MiB exactly, then one more sample.
  ASSERT_TRUE(history->Append(Batch(0, 131'072, 2)).ok());
  const absl::Status refused = history->CheckRoom(Batch(131'072, 1, 2));
  EXPECT_THAT(refused.message(), HasSubstr("to 3.0 MiB, over the limit of 3.0 MiB (131072 samples kept)"));
}

TEST(RunHistoryTest, ALimitBelowOneByteIsInvalid) {
  const absl::StatusOr<RunHistory> history = RunHistory::Create(0);
  EXPECT_EQ(history.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(history.status().message(), "max_bytes: must be >= 1, got 0");
}

}  // namespace
}  // namespace hotfire::client
