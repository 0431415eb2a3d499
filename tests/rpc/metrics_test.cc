// The metrics library: the text format (HELP/TYPE lines, labels, escaping,
// values), histogram bucket maths, concurrency and registration checks.
#include "embert/rpc/metrics.h"

#include <cmath>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace embert::rpc {
namespace {

using ::testing::HasSubstr;

TEST(MetricsText, CounterGaugeAndLabelsInRegistrationOrder) {
  MetricRegistry m;
  Counter& steps = m.AddCounter("x_steps_total", "Steps answered.");
  CounterFamily& rpcs = m.AddCounterFamily("x_rpcs_total", "Calls by method and code.", {"method", "code"});
  Gauge& open = m.AddGauge("x_open", "Open things.");
  steps.Increment();
  steps.Increment(2);
  rpcs.WithLabels({"Step", "OK"}).Increment(5);
  rpcs.WithLabels({"CreateSession", "INVALID_ARGUMENT"}).Increment();
  open.Set(3);
  open.Add(-0.5);
  EXPECT_EQ(m.TextFormat(),
            "# HELP x_steps_total Steps answered.\n"
            "# TYPE x_steps_total counter\n"
            "x_steps_total 3\n"
            "# HELP x_rpcs_total Calls by method and code.\n"
            "# TYPE x_rpcs_total counter\n"
            "x_rpcs_total{method=\"CreateSession\",code=\"INVALID_ARGUMENT\"} 1\n"
            "x_rpcs_total{method=\"Step\",code=\"OK\"} 5\n"
            "# HELP x_open Open things.\n"
            "# TYPE x_open gauge\n"
            "x_open 2.5\n");
}

TEST(MetricsText, EscapesLabelValuesAndHelp) {
  EXPECT_EQ(EscapeLabelValue("a\"b\\c\nd"), "a\\\"b\\\\c\\nd");
  EXPECT_EQ(EscapeHelp("a\"b\\c\nd"), "a\"b\\\\c\\nd");  // quotes stay in HELP
  MetricRegistry m;
  m.AddCounterFamily("x_total", "Line one\nline \\two", {"rule"}).WithLabels({"say \"hi\"\\\n"}).Increment();
  EXPECT_EQ(m.TextFormat(),
            "# HELP x_total Line one\\nline \\\\two\n"
            "# TYPE x_total counter\n"
            "x_total{rule=\"say \\\"hi\\\"\\\\\\n\"} 1\n");
}

TEST(MetricsText, SampleValues) {
  EXPECT_EQ(FormatSampleValue(0), "0");
  EXPECT_EQ(FormatSampleValue(0.1), "0.1");
  EXPECT_EQ(FormatSampleValue(1e-4), "0.0001");
  EXPECT_EQ(FormatSampleValue(17179869184.0), "17179869184");
  EXPECT_EQ(FormatSampleValue(std::numeric_limits<double>::infinity()), "+Inf");
  EXPECT_EQ(FormatSampleValue(-std::numeric_limits<double>::infinity()), "-Inf");
  EXPECT_EQ(FormatSampleValue(std::nan("")), "NaN");
  EXPECT_EQ(FormatSampleValue(1e-5), "1e-05");
  // shortest text that reads back as the same double
  const double third = 1.0 / 3.0;
  EXPECT_EQ(std::stod(FormatSampleValue(third)), third);
}

TEST(MetricsText, FunctionMetricsAreReadAtEachScrape) {
  MetricRegistry m;
  int sessions = 2;
  m.AddGaugeFunction("x_sessions", "Open sessions.", [&] { return sessions; });
  m.AddCounterFunction("x_created_total", "Created.", [] { return 7.0; });
  EXPECT_THAT(m.TextFormat(), HasSubstr("# TYPE x_sessions gauge\nx_sessions 2\n"));
  sessions = 5;
  EXPECT_THAT(m.TextFormat(), HasSubstr("\nx_sessions 5\n"));
  EXPECT_THAT(m.TextFormat(), HasSubstr("# TYPE x_created_total counter\nx_created_total 7\n"));
}

TEST(Histogram, BoundsAreInclusiveAndBucketsCumulative) {
  Histogram h({1, 2, 5});
  for (double v : {0.5, 1.0, 1.5, 2.0, 4.0, 5.0, 6.0, 100.0}) h.Observe(v);
  const Histogram::Snapshot s = h.Read();
  // <=1: 0.5, 1 | <=2: +1.5, 2 | <=5: +4, 5 | +Inf: +6, 100
  EXPECT_EQ(s.cumulative, (std::vector<uint64_t>{2, 4, 6, 8}));
  EXPECT_EQ(s.count(), 8u);
  EXPECT_DOUBLE_EQ(s.sum, 0.5 + 1 + 1.5 + 2 + 4 + 5 + 6 + 100);
}

TEST(Histogram, NaNGoesToInfAlone) {
  Histogram h({1});
  h.Observe(std::nan(""));
  h.Observe(-3);  // below every bound: the first bucket
  const Histogram::Snapshot s = h.Read();
  EXPECT_EQ(s.cumulative, (std::vector<uint64_t>{1, 2}));
  EXPECT_TRUE(std::isnan(s.sum));
}

TEST(Histogram, TextHasBucketsSumAndCount) {
  MetricRegistry m;
  HistogramFamily& f = m.AddHistogramFamily("x_seconds", "Time.", {"kind"}, {0.005, 0.25});
  f.WithLabels({"a"}).Observe(0.005);
  f.WithLabels({"a"}).Observe(1);
  m.AddHistogram("y_size", "Size.", {1, 2}).Observe(2);
  EXPECT_EQ(m.TextFormat(),
            "# HELP x_seconds Time.\n"
            "# TYPE x_seconds histogram\n"
            "x_seconds_bucket{kind=\"a\",le=\"0.005\"} 1\n"
            "x_seconds_bucket{kind=\"a\",le=\"0.25\"} 1\n"
            "x_seconds_bucket{kind=\"a\",le=\"+Inf\"} 2\n"
            "x_seconds_sum{kind=\"a\"} 1.005\n"
            "x_seconds_count{kind=\"a\"} 2\n"
            "# HELP y_size Size.\n"
            "# TYPE y_size histogram\n"
            "y_size_bucket{le=\"1\"} 0\n"
            "y_size_bucket{le=\"2\"} 1\n"
            "y_size_bucket{le=\"+Inf\"} 1\n"
            "y_size_sum 2\n"
            "y_size_count 1\n");
}

TEST(Histogram, BucketHelpers) {
  EXPECT_EQ(ExponentialBuckets(1, 2, 4), (std::vector<double>{1, 2, 4, 8}));
  const std::vector<double> latency = LatencyBucketsSeconds();
  EXPECT_EQ(latency.front(), 0.0001);
  EXPECT_EQ(latency.back(), 10);
  EXPECT_TRUE(std::is_sorted(latency.begin(), latency.end()));
}

TEST(Metrics, ConcurrentUpdatesAreAllCounted) {
  MetricRegistry m;
  Counter& c = m.AddCounter("x_total", "n");
  Histogram& h = m.AddHistogram("x_seconds", "t", {0.5});
  CounterFamily& calls = m.AddCounterFamily("x_rpcs_total", "calls", {"method", "code"});
  MethodCalls step(calls, "Step");
  constexpr int kThreads = 4, kEach = 20000;
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < kEach; ++i) {
        c.Increment();
        h.Observe(t % 2 == 0 ? 0.25 : 1.0);
        step.Record(i % 4 == 0 ? absl::StatusCode::kInvalidArgument : absl::StatusCode::kOk);
      }
    });
  }
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(c.value(), uint64_t{kThreads * kEach});
  const Histogram::Snapshot s = h.Read();
  EXPECT_EQ(s.cumulative, (std::vector<uint64_t>{kThreads * kEach / 2, kThreads * kEach}));
  EXPECT_DOUBLE_EQ(s.sum, kThreads * kEach / 2 * (0.25 + 1.0));
  EXPECT_EQ(calls.WithLabels({"Step", "OK"}).value(), uint64_t{kThreads * kEach * 3 / 4});
  EXPECT_EQ(calls.WithLabels({"Step", "INVALID_ARGUMENT"}).value(), uint64_t{kThreads * kEach / 4});
}

TEST(Metrics, MethodCallsNamesTheCode) {
  MetricRegistry m;
  CounterFamily& calls = m.AddCounterFamily("x_rpcs_total", "calls", {"method", "code"});
  MethodCalls close(calls, "CloseSession");
  close.Record(absl::StatusCode::kNotFound);
  close.Record(static_cast<absl::StatusCode>(99));  // not a gRPC code
  EXPECT_THAT(m.TextFormat(), HasSubstr("x_rpcs_total{method=\"CloseSession\",code=\"NOT_FOUND\"} 1\n"));
  EXPECT_THAT(m.TextFormat(), HasSubstr("x_rpcs_total{method=\"CloseSession\",code=\"UNKNOWN\"} 1\n"));
}

TEST(Metrics, NamesAreChecked) {
  EXPECT_TRUE(ValidateMetricName("embertd_steps_total").ok());
  EXPECT_TRUE(ValidateMetricName("a:b_c1").ok());
  EXPECT_THAT(ValidateMetricName("1abc").message(), HasSubstr("'1abc'"));
  EXPECT_FALSE(ValidateMetricName("a-b").ok());
  EXPECT_FALSE(ValidateMetricName("").ok());
  EXPECT_TRUE(ValidateLabelName("method").ok());
  EXPECT_THAT(ValidateLabelName("le").message(), HasSubstr("reserved"));
  EXPECT_THAT(ValidateLabelName("__name__").message(), HasSubstr("reserved"));
  EXPECT_FALSE(ValidateLabelName("a:b").ok());
}

TEST(MetricsDeathTest, RegistrationMistakesAbort) {
  EXPECT_DEATH(
      {
        MetricRegistry m;
        m.AddCounter("x_total", "a");
        m.AddGauge("x_total", "b");
      },
      "metric 'x_total' added twice");
  EXPECT_DEATH({ MetricRegistry().AddCounter("bad-name", "a"); }, "bad-name");
  EXPECT_DEATH({ MetricRegistry().AddCounterFamily("x_total", "a", {"le"}); }, "reserved");
  EXPECT_DEATH({ MetricRegistry().AddHistogram("x", "a", {2, 1}); }, "strictly increasing");
  EXPECT_DEATH(
      {
        MetricRegistry m;
        m.AddCounterFamily("x_total", "a", {"method"}).WithLabels({"a", "b"});
      },
      "2 label values for 1 label names");
}

}  // namespace
}  // namespace embert::rpc
