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
  rpc::MetricRegistry metrics;
  ServerStatsRecorder r(4, metrics);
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

TEST(StatsTest, MetricsFollowTheSameEvents) {
  rpc::MetricRegistry metrics;
  ServerStatsRecorder r(8, metrics);
  // milliseconds whose sums in seconds are exact binary fractions
  r.RecordBatch(1, 250);
  r.RecordBatch(3, 500);
  r.RecordBatch(0, 99);  // no model call: not a batch
  r.RecordStep(250, 1);
  r.RecordStep(500, 2.5);
  r.RecordRevision("loop_escape");
  r.RecordRevision("loop_escape");
  r.RecordRevision("say \"no\"");
  r.sessions_created += 3;
  v1::ServerStats s;
  r.Snapshot(&s);
  EXPECT_EQ(s.revisions().at("loop_escape"), 2u);
  EXPECT_EQ(s.revisions().at("say \"no\""), 1u);
  const std::string text = metrics.TextFormat();
  for (const char* line : {
           "embertd_steps_total 2\n",
           "embertd_sessions_created_total 3\n",
           // 0.25 s and 0.5 s: a bound's bucket includes the bound
           "embertd_step_latency_seconds_bucket{le=\"0.1\"} 0\n",
           "embertd_step_latency_seconds_bucket{le=\"0.25\"} 1\n",
           "embertd_step_latency_seconds_bucket{le=\"0.5\"} 2\n",
           "embertd_step_latency_seconds_bucket{le=\"+Inf\"} 2\n",
           "embertd_step_latency_seconds_sum 0.75\n",
           "embertd_step_latency_seconds_count 2\n",
           "embertd_step_queue_wait_seconds_count 2\n",
           "embertd_batch_model_seconds_count 2\n",
           "embertd_batch_model_seconds_sum 0.75\n",
           // 1 and 3 network steps; the buckets go up to max_batch = 8
           "embertd_batch_size_bucket{le=\"1\"} 1\n",
           "embertd_batch_size_bucket{le=\"2\"} 1\n",
           "embertd_batch_size_bucket{le=\"4\"} 2\n",
           "embertd_batch_size_bucket{le=\"8\"} 2\n",
           "embertd_batch_size_sum 4\n",
           "embertd_batch_size_count 2\n",
           "embertd_step_revisions_total{rule=\"loop_escape\"} 2\n",
           "embertd_step_revisions_total{rule=\"say \\\"no\\\"\"} 1\n",
       }) {
    EXPECT_NE(text.find(line), std::string::npos) << line << " not in\n" << text;
  }
  EXPECT_EQ(text.find("embertd_batch_size_bucket{le=\"16\"}"), std::string::npos) << text;
}

}  // namespace
}  // namespace embert::server
