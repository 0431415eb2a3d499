#include "embert/server/stats.h"

#include <gtest/gtest.h>

namespace embert::server {
namespace {

TEST(StatsTest, NearestRankPercentiles) {
  std::vector<double> s;
  for (int i = 1; i <= 100; ++i) s.push_back(i);
  EXPECT_EQ(Percentile(s, 50), 50);
  EXPECT_EQ(Percentile(s, 95), 95);
  EXPECT_EQ(Percentile(s, 99), 99);
  EXPECT_EQ(Percentile(s, 100), 100);
  EXPECT_EQ(Percentile(s, 0), 1);
  EXPECT_EQ(Percentile({7.0}, 99), 7);
}

TEST(StatsTest, WindowKeepsTheLatestSamples) {
  LatencyWindow w(4);
  for (double x : {100.0, 100.0, 1.0, 2.0, 3.0, 4.0}) w.Add(x);
  v1::LatencySummary s;
  w.Summarize(&s);
  EXPECT_EQ(s.count(), 4u);
  EXPECT_EQ(s.max_ms(), 4);
  EXPECT_EQ(s.p50_ms(), 2);
  EXPECT_DOUBLE_EQ(s.mean_ms(), 2.5);
}

TEST(StatsTest, CountersBatchesAndErrors) {
  ServerStatsRecorder r(4);
  r.RecordBatch(1, 10);
  r.RecordBatch(4, 20);
  r.RecordBatch(4, 30);
  r.RecordBatch(0, 99);  // recoveries only: no model call
  r.RecordStep(12, 1);
  r.RecordError(absl::StatusCode::kInvalidArgument, true);
  r.RecordError(absl::StatusCode::kNotFound, false);
  r.RecordError(absl::StatusCode::kResourceExhausted, false);
  r.RecordError(absl::StatusCode::kFailedPrecondition, true);
  r.RecordError(absl::StatusCode::kFailedPrecondition, false);
  v1::ServerStats s;
  r.Snapshot(&s);
  EXPECT_EQ(s.batches(), 3u);
  ASSERT_EQ(s.batch_size_counts_size(), 4);
  EXPECT_EQ(s.batch_size_counts(0), 1u);
  EXPECT_EQ(s.batch_size_counts(3), 2u);
  EXPECT_EQ(s.model_latency().count(), 3u);
  EXPECT_EQ(s.model_latency().p50_ms(), 20);
  EXPECT_EQ(s.steps(), 1u);
  EXPECT_EQ(s.step_latency().p99_ms(), 12);
  EXPECT_EQ(s.invalid_requests(), 1u);
  EXPECT_EQ(s.not_found(), 1u);
  EXPECT_EQ(s.capacity_refusals(), 1u);
  EXPECT_EQ(s.step_errors(), 1u);
}

}  // namespace
}  // namespace embert::server
