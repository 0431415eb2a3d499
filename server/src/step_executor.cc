#include "embert/server/step_executor.h"

#include <algorithm>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "embert/server/session_registry.h"

namespace embert::server {
namespace {

// DEADLINE_EXCEEDED or CANCELLED when `job`'s call no longer waits for its step at `now`
absl::Status Abandoned(const StepJob& job, absl::Time now) {
  if (now >= job.deadline) {
    return absl::DeadlineExceededError(
        absl::StrCat("the call's deadline passed ", absl::FormatDuration(now - job.deadline),
                     " before its step started (queued ", absl::FormatDuration(now - job.enqueued),
                     "); the step was not applied"));
  }
  if (job.cancelled && job.cancelled()) {
    return absl::CancelledError("the call was cancelled before its step started; the step was not applied");
  }
  return absl::OkStatus();
}

// OK when `job` names no step index or the session's next one; OK with
// job->replay for a retry of the session's last step; FAILED_PRECONDITION
// naming both indices otherwise.
absl::Status CheckStepIndex(const SessionEntry& e, StepJob* job) ABSL_EXCLUSIVE_LOCKS_REQUIRED(e.mu) {
  job->replay = false;
  if (!job->expected_step.has_value()) return absl::OkStatus();
  const uint64_t next = static_cast<uint64_t>(e.policy_state.steps);
  if (*job->expected_step == next) return absl::OkStatus();
  if (next > 0 && *job->expected_step == next - 1 && e.last_response != nullptr) {
    job->replay = true;
    return absl::OkStatus();
  }
  return absl::FailedPreconditionError(
      absl::StrCat("step = ", *job->expected_step, ", but the session's next step is ", next));
}

// reused across calls on this thread so that the step path does not allocate
struct StepBuffers {
  std::vector<model::Session*> sessions;
  std::vector<model::StepInput> inputs;
  std::vector<model::StepOutput> outputs;
  std::vector<absl::Status> statuses;
  std::vector<StepJob*> network;
  std::vector<SessionEntry*> locked;
};

// which steps need the network (the session's policy may decide a reported failure alone);
// an action the client reports other than the decision becomes the model's previous one
void SelectNetworkSteps(const model::Model& model, std::span<StepJob* const> jobs, StepBuffers& b) {
  const absl::Time now = absl::Now();
  for (StepJob* job : jobs) {
    SessionEntry& e = *job->session;
    e.mu.AssertHeld();
    job->model_ms = 0;
    job->batch_size = 0;
    job->network = false;
    // a call nobody waits for any more is not applied: a retry would apply it a second time
    job->status = Abandoned(*job, now);
    if (!job->status.ok()) continue;
    job->status = CheckStepIndex(e, job);
    if (!job->status.ok() || job->replay) continue;
    absl::StatusOr<bool> needs = e.policy->NeedsNetwork(e.policy_state, job->outcome);
    job->status = needs.status();
    if (job->status.ok())
      job->status = policy::TakeReportedAction(model, e.session, e.policy_state, job->outcome);
    job->network = needs.ok() && *needs;
    if (job->status.ok() && job->network) {
      b.network.push_back(job);
      b.sessions.push_back(&e.session);
      b.inputs.push_back(job->input.input);
    }
  }
}

// the network steps in one Model::StepBatch
void RunNetworkSteps(const model::Model& model, StepBuffers& b, ServerStatsRecorder* stats) {
  const size_t n = b.network.size();
  if (b.outputs.size() < n) b.outputs.resize(n);
  b.statuses.assign(n, absl::OkStatus());
  // hand each job's output buffers to the model, keeping their capacity
  for (size_t i = 0; i < n; ++i) std::swap(b.outputs[i], b.network[i]->output);
  absl::Time t0 = absl::Now();
  // a step whose values are not finite fails alone, its session as before the step (the
  // model undoes it), before the policy decides anything on it
  absl::Status s = model.StepBatch(b.sessions, b.inputs, std::span(b.outputs.data(), n), b.statuses);
  double model_ms = absl::ToDoubleMilliseconds(absl::Now() - t0);
  stats->RecordBatch(static_cast<int>(n), model_ms);
  for (size_t i = 0; i < n; ++i) {
    std::swap(b.outputs[i], b.network[i]->output);
    b.network[i]->status = s.ok() ? b.statuses[i] : s;
    if (s.ok() && !b.statuses[i].ok()) stats->nonfinite_steps++;
    b.network[i]->model_ms = model_ms;
    b.network[i]->batch_size = static_cast<int>(n);
  }
}

// the policy's decision, applied to the model session once
void ApplyDecisions(const model::Model& model, std::span<StepJob* const> jobs) {
  for (StepJob* job : jobs) {
    SessionEntry& e = *job->session;
    e.mu.AssertHeld();
    if (job->replay) {  // nothing to apply: the call is answered with the stored response
      job->session_bytes = static_cast<int64_t>(e.session.bytes() + e.policy_state.bytes());
      continue;
    }
    if (job->status.ok()) {
      if (!job->network) {
        job->output = e.policy_state.last_network;  // a recovery reuses the last step's output
      }
      const model::StepInput& in = job->input.input;
      const policy::Observation obs{in.agent_yaw_deg, in.camera_horizon_deg,
                                    static_cast<int>(in.views[0].detections.size())};
      job->status = e.policy->Decide(e.policy_state, job->outcome, obs, job->network ? &job->output : nullptr,
                                     &job->decision);
    }
    if (job->status.ok()) job->status = policy::ApplyDecision(model, e.session, job->decision);
    job->session_bytes = static_cast<int64_t>(e.session.bytes() + e.policy_state.bytes());
  }
}

}  // namespace

void RunStepJobs(const model::Model& model, std::span<StepJob* const> jobs, ServerStatsRecorder* stats) {
  thread_local StepBuffers buffers;
  StepBuffers& b = buffers;
  b.sessions.clear();
  b.inputs.clear();
  b.network.clear();
  b.locked.clear();
  // one global lock order (by address) for the batch's distinct sessions
  for (StepJob* job : jobs) b.locked.push_back(job->session.get());
  std::sort(b.locked.begin(), b.locked.end());
  for (SessionEntry* e : b.locked) e->mu.Lock();
  SelectNetworkSteps(model, jobs, b);
  if (!b.network.empty()) RunNetworkSteps(model, b, stats);
  ApplyDecisions(model, jobs);
  for (auto it = b.locked.rbegin(); it != b.locked.rend(); ++it) (*it)->mu.Unlock();
}

}  // namespace embert::server
