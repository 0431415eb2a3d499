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

ServerStatsRecorder::ServerStatsRecorder(int max_batch)
    : start_(absl::Now()), batch_sizes_(static_cast<size_t>(std::max(1, max_batch))) {}

void ServerStatsRecorder::RecordBatch(int network_steps, double model_ms) {
  if (network_steps <= 0) return;
  batches_++;
  size_t k = std::min(static_cast<size_t>(network_steps), batch_sizes_.size()) - 1;
  batch_sizes_[k]++;
  model_latency_.Add(model_ms);
}

void ServerStatsRecorder::RecordStep(double total_ms, double queue_ms) {
  steps++;
  step_latency_.Add(total_ms);
  queue_latency_.Add(queue_ms);
}

void ServerStatsRecorder::RecordRevision(std::string_view rule) {
  absl::MutexLock l(&revisions_mu_);
  auto it = revisions_.find(rule);
  if (it == revisions_.end()) it = revisions_.emplace(std::string(rule), 0).first;
  ++it->second;
}

void ServerStatsRecorder::RecordError(absl::StatusCode code, bool is_step) {
  switch (code) {
    case absl::StatusCode::kInvalidArgument: invalid_requests++; break;
    case absl::StatusCode::kNotFound: not_found++; break;
    case absl::StatusCode::kResourceExhausted: capacity_refusals++; break;
    case absl::StatusCode::kUnauthenticated: unauthenticated++; break;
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
  {
    absl::MutexLock l(&revisions_mu_);
    for (const auto& [rule, n] : revisions_) (*out->mutable_revisions())[rule] = n;
  }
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
