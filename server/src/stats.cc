#include "embert/server/stats.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace embert::server {

LatencyWindow::LatencyWindow(int capacity) : capacity_(capacity) {}

void LatencyWindow::Add(double ms) {
  absl::MutexLock l(&mu_);
  if (static_cast<int>(samples_.size()) < capacity_) {
    samples_.push_back(ms);
  } else {
    samples_[next_] = ms;
    next_ = (next_ + 1) % capacity_;
  }
}

double Percentile(const std::vector<double>& sorted, double q) {
  // nearest rank: the smallest sample with at least q% of samples at or below it
  size_t n = sorted.size();
  size_t rank = static_cast<size_t>(std::ceil(q / 100.0 * static_cast<double>(n)));
  rank = std::clamp<size_t>(rank, 1, n);
  return sorted[rank - 1];
}

void LatencyWindow::Summarize(v1::LatencySummary* out) const {
  std::vector<double> s;
  {
    absl::MutexLock l(&mu_);
    s = samples_;
  }
  out->set_count(s.size());
  if (s.empty()) return;
  std::sort(s.begin(), s.end());
  out->set_mean_ms(std::accumulate(s.begin(), s.end(), 0.0) / static_cast<double>(s.size()));
  out->set_p50_ms(Percentile(s, 50));
  out->set_p95_ms(Percentile(s, 95));
  out->set_p99_ms(Percentile(s, 99));
  out->set_max_ms(s.back());
}

namespace {

std::vector<double> BatchSizeBuckets(int max_batch) {
  // 1, 2, 4, ... up to the first power of two >= max_batch
  int n = 1;
  while ((1 << (n - 1)) < max_batch) ++n;
  return rpc::ExponentialBuckets(1, 2, n);
}

}  // namespace

ServerStatsRecorder::ServerStatsRecorder(int max_batch, rpc::MetricRegistry& metrics)
    : start_(absl::Now()),
      batch_sizes_(static_cast<size_t>(std::max(1, max_batch))),
      step_seconds_(metrics.AddHistogram(
          "embertd_step_latency_seconds",
          "Time from a Step call's arrival to its answer, queueing included (steps applied OK).",
          rpc::LatencyBucketsSeconds())),
      queue_seconds_(
          metrics.AddHistogram("embertd_step_queue_wait_seconds",
                               "Time an answered step waited in the batcher's queue before its batch.",
                               rpc::LatencyBucketsSeconds())),
      model_seconds_(metrics.AddHistogram("embertd_batch_model_seconds",
                                          "Time of one model call (StepBatch) over a batch of network steps.",
                                          rpc::LatencyBucketsSeconds())),
      batch_size_(metrics.AddHistogram(
          "embertd_batch_size", "Network steps per model call (steps a policy rule decided alone excluded).",
          BatchSizeBuckets(max_batch))),
      revisions_(metrics.AddCounterFamily(
          "embertd_step_revisions_total",
          "Steps whose decision a policy rule revised, once per rule and step.", {"rule"})) {
  auto read = [](const std::atomic<uint64_t>& c) { return [&c] { return static_cast<double>(c.load()); }; };
  metrics.AddCounterFunction("embertd_steps_total",
                             "Steps applied and answered OK, recoveries included (replays are not).",
                             read(steps));
  metrics.AddCounterFunction("embertd_steps_replayed_total",
                             "Retried steps answered with the stored response instead of running again.",
                             read(steps_replayed));
  metrics.AddCounterFunction("embertd_sessions_created_total", "Sessions created.", read(sessions_created));
  metrics.AddCounterFunction("embertd_sessions_closed_total", "Sessions closed by CloseSession.",
                             read(sessions_closed));
  metrics.AddCounterFunction("embertd_sessions_expired_total", "Sessions dropped after their idle timeout.",
                             read(sessions_expired));
  metrics.AddCounterFunction("embertd_sessions_restored_total",
                             "Sessions restored from state_dir at start-up.", read(sessions_restored));
  metrics.AddCounterFunction("embertd_state_write_errors_total",
                             "Writes to state_dir that failed (event=state_write_failed).",
                             read(state_write_errors));
  metrics.AddCounterFunction("embertd_unknown_failure_reasons_total",
                             "Steps whose reported failure reason the server did not know.",
                             read(unknown_failure_reasons));
  metrics.AddCounterFunction("embertd_nonfinite_steps_total",
                             "Network steps refused because a value was not finite.", read(nonfinite_steps));
}

void ServerStatsRecorder::RecordBatch(int network_steps, double model_ms) {
  if (network_steps <= 0) return;
  batches_++;
  size_t k = std::min(static_cast<size_t>(network_steps), batch_sizes_.size()) - 1;
  batch_sizes_[k]++;
  model_latency_.Add(model_ms);
  batch_size_.Observe(network_steps);
  model_seconds_.Observe(model_ms / 1000);
}

void ServerStatsRecorder::RecordStep(double total_ms, double queue_ms) {
  steps++;
  step_latency_.Add(total_ms);
  queue_latency_.Add(queue_ms);
  step_seconds_.Observe(total_ms / 1000);
  queue_seconds_.Observe(queue_ms / 1000);
}

void ServerStatsRecorder::RecordRevision(std::string_view rule) {
  revisions_.WithLabels({std::string(rule)}).Increment();
}

void ServerStatsRecorder::RecordError(absl::StatusCode code, bool is_step) {
  switch (code) {
    case absl::StatusCode::kInvalidArgument:
      invalid_requests++;
      break;
    case absl::StatusCode::kNotFound:
      not_found++;
      break;
    case absl::StatusCode::kResourceExhausted:
      capacity_refusals++;
      break;
    case absl::StatusCode::kUnauthenticated:
      unauthenticated++;
      break;
    default:
      if (is_step) step_errors++;
      break;
  }
}

void ServerStatsRecorder::Snapshot(v1::ServerStats* out) const {
  out->set_uptime_s(absl::ToDoubleSeconds(absl::Now() - start_));
  out->set_sessions_created(sessions_created);
  out->set_sessions_closed(sessions_closed);
  out->set_sessions_expired(sessions_expired);
  out->set_sessions_restored(sessions_restored);
  out->set_state_write_errors(state_write_errors);
  out->set_steps(steps);
  out->set_unknown_failure_reasons(unknown_failure_reasons);
  out->set_steps_replayed(steps_replayed);
  revisions_.ForEach([out](const std::vector<std::string>& rule, const rpc::Counter& n) {
    (*out->mutable_revisions())[rule[0]] = n.value();
  });
  out->set_invalid_requests(invalid_requests);
  out->set_not_found(not_found);
  out->set_capacity_refusals(capacity_refusals);
  out->set_unauthenticated(unauthenticated);
  out->set_step_errors(step_errors);
  out->set_nonfinite_steps(nonfinite_steps);
  out->set_batches(batches_);
  out->clear_batch_size_counts();
  for (const auto& c : batch_sizes_) out->add_batch_size_counts(c.load());
  step_latency_.Summarize(out->mutable_step_latency());
  model_latency_.Summarize(out->mutable_model_latency());
  queue_latency_.Summarize(out->mutable_queue_latency());
}

}  // namespace embert::server
