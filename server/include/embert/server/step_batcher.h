// Dynamic batching of Step calls (issue 6, item 4): queued steps of different
// sessions are gathered, up to max_batch and waiting at most max_queue_delay
// after the oldest arrived or the worker became free (whichever is later), and
// handed to one executor call. Steps of one session run one at a time, in the
// order they were submitted.
#ifndef EMBERT_SERVER_STEP_BATCHER_H_
#define EMBERT_SERVER_STEP_BATCHER_H_

#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_set.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "embert/model/model.h"
#include "embert/panorama/panorama.h"
#include "embert/policy/policy.h"
#include "embert/server/convert.h"
#include "embert/v1/agent.pb.h"

namespace embert::server {

struct SessionEntry;

// One queued step. The executor fills `output` and `status`; `done` then runs
// once, on a worker thread, outside the batcher's lock.
struct StepJob {
  std::shared_ptr<SessionEntry> session;  // the key: one job per session runs at a time
  // what the request reports of the session's previous action
  policy::Outcome outcome;
  bool network = true;        // set by the executor: false when a policy rule decided the step alone
  policy::Decision decision;  // set by the executor
  panorama::PanoramaInput input;
  model::StepOutput output;
  absl::Status status;
  int64_t session_bytes = 0;  // the session's bytes after the step
  absl::Time enqueued;
  absl::Time started;  // when its batch began
  // The call's deadline, and whether its client has cancelled it (null: never).
  // The executor does not run a job whose deadline has passed or whose call was
  // cancelled when its batch begins: nobody waits for its answer.
  absl::Time deadline = absl::InfiniteFuture();
  std::function<bool()> cancelled;
  // StepRequest.step when set; the executor sets `replay` for a retry of the
  // session's last step, whose stored response then answers the call
  std::optional<uint32_t> expected_step;
  bool replay = false;
  double model_ms = 0;  // time of the model call that produced it
  int batch_size = 0;   // network steps in that call (0 for a recovery)
  std::function<void(StepJob&)> done;
};

class StepBatcher {
 public:
  struct Options {
    int max_batch = 8;
    absl::Duration max_queue_delay = absl::Microseconds(2000);
    int workers = 1;
  };
  // Runs jobs of distinct sessions; fills each job's status and output.
  using Executor = std::function<void(std::span<StepJob* const> jobs)>;

  StepBatcher(Options options, Executor executor);
  ~StepBatcher();  // Stop()
  StepBatcher(const StepBatcher&) = delete;
  StepBatcher& operator=(const StepBatcher&) = delete;

  // Queues a job. UNAVAILABLE once Stop() has begun (the job is not run and
  // its `done` is not called).
  absl::Status Submit(std::unique_ptr<StepJob> job);

  // Runs every queued job, then joins the workers. Idempotent.
  void Stop();

  int queued() const;

 private:
  void WorkerLoop();
  // Moves up to max_batch runnable jobs (first of their session in the queue,
  // session not running) into `batch`; returns how many are runnable.
  int CountRunnable() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void TakeBatch(std::vector<std::unique_ptr<StepJob>>* batch) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  bool HasRunnableOrStopping() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  bool BatchFullOrStopping() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::Time OldestRunnable() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const Options options_;
  const Executor executor_;
  mutable absl::Mutex mu_;
  std::deque<std::unique_ptr<StepJob>> queue_ ABSL_GUARDED_BY(mu_);
  absl::flat_hash_set<const SessionEntry*> running_ ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::vector<std::thread> workers_;
  absl::Mutex stop_mu_;  // serialises Stop()
};

}  // namespace embert::server

#endif  // EMBERT_SERVER_STEP_BATCHER_H_
