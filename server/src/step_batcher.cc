#include "embert/server/step_batcher.h"

#include <algorithm>

namespace embert::server {

StepBatcher::StepBatcher(Options options, Executor executor)
    : options_(options), executor_(std::move(executor)) {
  for (int i = 0; i < options_.workers; ++i) workers_.emplace_back([this] { WorkerLoop(); });
}

StepBatcher::~StepBatcher() { Stop(); }

absl::Status StepBatcher::Submit(std::unique_ptr<StepJob> job) {
  absl::MutexLock l(&mu_);
  if (stopping_) return absl::UnavailableError("server is shutting down");
  job->enqueued = absl::Now();
  queue_.push_back(std::move(job));
  return absl::OkStatus();
}

void StepBatcher::Stop() {
  absl::MutexLock stop(&stop_mu_);
  {
    absl::MutexLock l(&mu_);
    stopping_ = true;
  }
  for (std::thread& t : workers_) {
    if (t.joinable()) t.join();
  }
}

int StepBatcher::queued() const {
  absl::MutexLock l(&mu_);
  return static_cast<int>(queue_.size());
}

int StepBatcher::CountRunnable() const {
  // a job is runnable if no earlier queued job and no running job has its session
  absl::flat_hash_set<const SessionEntry*> seen;
  int n = 0;
  for (const auto& job : queue_) {
    const SessionEntry* s = job->session.get();
    if (!running_.contains(s) && seen.insert(s).second)
      ++n;
    else
      seen.insert(s);
    if (n >= options_.max_batch) break;
  }
  return n;
}

absl::Time StepBatcher::OldestRunnable() const {
  absl::flat_hash_set<const SessionEntry*> seen;
  for (const auto& job : queue_) {
    const SessionEntry* s = job->session.get();
    if (!running_.contains(s) && !seen.contains(s)) return job->enqueued;
    seen.insert(s);
  }
  return absl::InfiniteFuture();
}

void StepBatcher::TakeBatch(std::vector<std::unique_ptr<StepJob>>* batch) {
  absl::flat_hash_set<const SessionEntry*> seen;
  for (auto it = queue_.begin();
       it != queue_.end() && static_cast<int>(batch->size()) < options_.max_batch;) {
    const SessionEntry* s = (*it)->session.get();
    bool runnable = !running_.contains(s) && !seen.contains(s);
    seen.insert(s);
    if (runnable) {
      running_.insert(s);
      batch->push_back(std::move(*it));
      it = queue_.erase(it);
    } else {
      ++it;
    }
  }
}

bool StepBatcher::HasRunnableOrStopping() const {
  return (stopping_ && queue_.empty()) || CountRunnable() > 0;
}

bool StepBatcher::BatchFullOrStopping() const { return stopping_ || CountRunnable() >= options_.max_batch; }

void StepBatcher::WorkerLoop() {
  std::vector<std::unique_ptr<StepJob>> batch;
  std::vector<StepJob*> jobs;
  absl::Time free_since = absl::Now();  // when this worker finished its last batch
  for (;;) {
    {
      absl::MutexLock l(&mu_);
      mu_.Await(absl::Condition(this, &StepBatcher::HasRunnableOrStopping));
      if (stopping_ && queue_.empty()) return;
      // Wait for a full batch, at most max_queue_delay after the oldest job arrived or after
      // this worker became free, whichever is later. Counting from arrival alone, the jobs
      // that queued up behind a long batch would be overdue the moment it ended and leave at
      // once, without the sessions of that batch, whose next steps come a moment later: the
      // sessions split into cohorts that alternate and never share a batch.
      absl::Time deadline = std::max(OldestRunnable(), free_since) + options_.max_queue_delay;
      mu_.AwaitWithDeadline(absl::Condition(this, &StepBatcher::BatchFullOrStopping), deadline);
      TakeBatch(&batch);
    }
    if (batch.empty()) continue;
    jobs.clear();
    absl::Time started = absl::Now();
    for (auto& job : batch) {
      job->started = started;
      jobs.push_back(job.get());
    }
    executor_(jobs);
    // answered before their sessions take their next steps: `done` may keep what the
    // next step reads (SessionEntry::last_response)
    for (auto& job : batch) {
      if (job->done) job->done(*job);
    }
    {
      absl::MutexLock l(&mu_);
      for (auto& job : batch) running_.erase(job->session.get());
    }
    batch.clear();
    free_since = absl::Now();
  }
}

}  // namespace embert::server
