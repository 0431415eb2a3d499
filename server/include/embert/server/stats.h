// Counters and latency percentiles of embertd, served by GetStats, and the
// same events as Prometheus metrics (embertd_*, docs/operations.md, Metrics).
#ifndef EMBERT_SERVER_STATS_H_
#define EMBERT_SERVER_STATS_H_

#include <atomic>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "embert/rpc/metrics.h"
#include "embert/v1/agent.pb.h"

namespace embert::server {

// The last `capacity` samples of a latency, in milliseconds. Thread-safe.
class LatencyWindow {
 public:
  explicit LatencyWindow(int capacity = 4096);
  void Add(double ms);
  // count, mean, p50/p95/p99 (nearest rank) and max over the window.
  void Summarize(v1::LatencySummary* out) const;

 private:
  const int capacity_;
  mutable absl::Mutex mu_;
  std::vector<double> samples_ ABSL_GUARDED_BY(mu_);
  int next_ ABSL_GUARDED_BY(mu_) = 0;
};

// Nearest-rank percentile of `sorted` (ascending, non-empty), q in [0, 100].
double Percentile(const std::vector<double>& sorted, double q);

// Thread-safe.
class ServerStatsRecorder {
 public:
  // Adds its metrics to `metrics`, which must outlive it: the counters below
  // (read at each scrape), the step, queue-wait and model-time histograms, the
  // batch-size histogram and the revisions by rule.
  ServerStatsRecorder(int max_batch, rpc::MetricRegistry& metrics);

  std::atomic<uint64_t> sessions_created{0};
  std::atomic<uint64_t> sessions_closed{0};
  std::atomic<uint64_t> sessions_expired{0};
  std::atomic<uint64_t> sessions_restored{0};
  std::atomic<uint64_t> state_write_errors{0};
  std::atomic<uint64_t> steps{0};
  std::atomic<uint64_t> unknown_failure_reasons{0};
  std::atomic<uint64_t> steps_replayed{0};
  std::atomic<uint64_t> invalid_requests{0};
  std::atomic<uint64_t> not_found{0};
  std::atomic<uint64_t> capacity_refusals{0};
  std::atomic<uint64_t> unauthenticated{0};
  std::atomic<uint64_t> step_errors{0};
  // network steps refused because a value was not finite (also step_errors)
  std::atomic<uint64_t> nonfinite_steps{0};

  // A batch of `network_steps` (recoveries excluded) that took `model_ms`.
  void RecordBatch(int network_steps, double model_ms);
  void RecordStep(double total_ms, double queue_ms);
  // Counts a step that `rule` revised (once per rule and step).
  void RecordRevision(std::string_view rule);
  // Counts a refusal by its code (INVALID_ARGUMENT, NOT_FOUND, ...).
  void RecordError(absl::StatusCode code, bool is_step);

  // Everything but the session gauges, which the caller fills.
  void Snapshot(v1::ServerStats* out) const;

 private:
  const absl::Time start_;
  std::atomic<uint64_t> batches_{0};
  std::vector<std::atomic<uint64_t>> batch_sizes_;
  LatencyWindow step_latency_;
  LatencyWindow model_latency_;
  LatencyWindow queue_latency_;
  rpc::Histogram& step_seconds_;
  rpc::Histogram& queue_seconds_;
  rpc::Histogram& model_seconds_;
  rpc::Histogram& batch_size_;
  rpc::CounterFamily& revisions_;  // {rule}; GetStats' revisions too
};

}  // namespace embert::server

#endif  // EMBERT_SERVER_STATS_H_
