// ReplayBuffer::AppendBatch against the naive path it replaces: one Append per sample. Whatever
// the capacity, the ring's state before the batch and the batch's size (inside the free room,
// across the wrap, longer than the whole ring), both must hold the same samples in the same
// order and remember the same last dropped sample.
#include "../../server/src/replay_buffer.h"

#include <cstdint>
#include <span>
#include <tuple>
#include <vector>

#include "gtest/gtest.h"

namespace hotfire::server {
namespace {

constexpr int kChannels = 3;
constexpr int kDetectors = 2;

// A sample's values, all distinct, from its sequence number: any slot mix-up shows.
double InputOf(int64_t sequence, int c) { return 1000.0 * static_cast<double>(sequence) + c + 0.5; }
DetectorOutput OutputOf(int64_t sequence, int d) {
  DetectorOutput o;
  o.residual = static_cast<double>(sequence) + 0.25 * d;
  o.delta = 2.0 * static_cast<double>(sequence) + d;
  o.s1 = -static_cast<double>(sequence);
  o.flag_s1 = (sequence + d) % 3 == 0;
  o.state = sequence % 2 == 0 ? DetectorState::kMonitoring : DetectorState::kCalibrating;
  return o;
}
int64_t TimeOf(int64_t sequence) { return 1'000'000 * sequence + 7; }

// Appends sequences [first, first + n) to `naive` one at a time and to `batched` in one call.
void AppendBoth(int64_t first, int64_t n, ReplayBuffer* naive, ReplayBuffer* batched) {
  std::vector<int64_t> t;
  std::vector<std::vector<double>> columns(kChannels);
  std::vector<DetectorOutput> rows;
  for (int64_t s = first; s < first + n; ++s) {
    t.push_back(TimeOf(s));
    std::vector<double> inputs;
    for (int c = 0; c < kChannels; ++c) {
      columns[c].push_back(InputOf(s, c));
      inputs.push_back(InputOf(s, c));
    }
    std::vector<DetectorOutput> row;
    for (int d = 0; d < kDetectors; ++d) row.push_back(OutputOf(s, d));
    rows.insert(rows.end(), row.begin(), row.end());
    naive->Append(s, TimeOf(s), inputs, row);
  }
  std::vector<std::span<const double>> spans(columns.begin(), columns.end());
  batched->AppendBatch(first, t, spans, rows);
}

void ExpectSameOutputs(std::span<const DetectorOutput> a, std::span<const DetectorOutput> b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t d = 0; d < a.size(); ++d) {
    EXPECT_EQ(a[d].residual, b[d].residual);
    EXPECT_EQ(a[d].delta, b[d].delta);
    EXPECT_EQ(a[d].s1, b[d].s1);
    EXPECT_EQ(a[d].flag_s1, b[d].flag_s1);
    EXPECT_EQ(a[d].state, b[d].state);
  }
}

void ExpectSame(const ReplayBuffer& naive, const ReplayBuffer& batched) {
  ASSERT_EQ(batched.size(), naive.size());
  for (int64_t i = 0; i < naive.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(batched.sequence(i), naive.sequence(i));
    EXPECT_EQ(batched.t_ns(i), naive.t_ns(i));
    const auto a = naive.inputs(i);
    const auto b = batched.inputs(i);
    ASSERT_EQ(b.size(), a.size());
    for (size_t c = 0; c < a.size(); ++c) EXPECT_EQ(b[c], a[c]);
    ExpectSameOutputs(naive.outputs(i), batched.outputs(i));
  }
  EXPECT_EQ(batched.dropped_any(), naive.dropped_any());
  EXPECT_EQ(batched.last_dropped_sequence(), naive.last_dropped_sequence());
  EXPECT_EQ(batched.last_dropped_t_ns(), naive.last_dropped_t_ns());
  ExpectSameOutputs(naive.last_dropped_outputs(), batched.last_dropped_outputs());
  EXPECT_EQ(batched.LowerBound(naive.size() > 0 ? naive.sequence(0) + 1 : 0),
            naive.LowerBound(naive.size() > 0 ? naive.sequence(0) + 1 : 0));
}

// (capacity, samples already held, batch size)
class ReplayBufferBatchTest : public testing::TestWithParam<std::tuple<int64_t, int64_t, int64_t>> {};

TEST_P(ReplayBufferBatchTest, AppendBatchHoldsWhatOneAppendPerSampleHolds) {
  const auto [capacity, before, batch] = GetParam();
  ReplayBuffer naive(capacity, kChannels, kDetectors);
  ReplayBuffer batched(capacity, kChannels, kDetectors);
  AppendBoth(0, before, &naive, &batched);
  ExpectSame(naive, batched);
  AppendBoth(before, batch, &naive, &batched);
  ExpectSame(naive, batched);
  // And a second batch after it, from wherever the first left the ring.
  AppendBoth(before + batch, batch, &naive, &batched);
  ExpectSame(naive, batched);
}

INSTANTIATE_TEST_SUITE_P(CapacitiesFillsAndSizes, ReplayBufferBatchTest,
                         testing::Combine(testing::Values<int64_t>(0, 1, 5, 16),
                                          testing::Values<int64_t>(0, 3, 5, 21),
                                          testing::Values<int64_t>(1, 4, 11, 40)));

TEST(ReplayBufferBatchTest, ABatchLongerThanTheRingKeepsItsLastSamplesAndDropsTheOneBefore) {
  ReplayBuffer ring(4, kChannels, kDetectors);
  ReplayBuffer unused(4, kChannels, kDetectors);
  AppendBoth(10, 2, &unused, &ring);  // holds 10, 11
  AppendBoth(12, 9, &unused, &ring);  // 12..20: only 17..20 stay, 16 is the last dropped
  ASSERT_EQ(ring.size(), 4);
  EXPECT_EQ(ring.sequence(0), 17);
  EXPECT_EQ(ring.sequence(3), 20);
  EXPECT_EQ(ring.t_ns(0), TimeOf(17));
  EXPECT_EQ(ring.inputs(2)[1], InputOf(19, 1));
  EXPECT_EQ(ring.outputs(3)[1].delta, 2.0 * 20 + 1);
  EXPECT_TRUE(ring.dropped_any());
  EXPECT_EQ(ring.last_dropped_sequence(), 16);
  EXPECT_EQ(ring.last_dropped_t_ns(), TimeOf(16));
  EXPECT_EQ(ring.last_dropped_outputs()[0].residual, 16.0);
}

}  // namespace
}  // namespace hotfire::server
