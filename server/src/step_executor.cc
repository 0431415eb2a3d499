#include "embert/server/step_executor.h"

#include <algorithm>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "embert/server/convert.h"
#include "embert/server/session_registry.h"

namespace embert::server {
namespace {

// FAILED_PRECONDITION when a reported failure does not fit the session.
absl::Status CheckRecoverable(const model::Model& model, const StepJob& job,
                              const SessionEntry& e) ABSL_EXCLUSIVE_LOCKS_REQUIRED(e.mu) {
  if (e.session.step() == 0 || e.last_action < 0) {
    return absl::FailedPreconditionError(
        "last_action_result reports a failure, but the session has taken no step yet");
  }
  const std::string& name = model.config().actions[e.last_action];
  v1::Action expected = ActionFromName(name);
  if (job.reported_action != v1::ACTION_UNSPECIFIED && job.reported_action != expected) {
    return absl::FailedPreconditionError(absl::StrCat(
        "last_action_result.action = ", v1::Action_Name(job.reported_action),
        " is not the session's last action ", v1::Action_Name(expected), " (", name, ")"));
  }
  return absl::OkStatus();
}

// After a step that ran: records in the session's outcome memory what the
// request reports of the session's previous action; then, when the chosen
// action is known to fail, replaces it (docs/api.md, "Known failures"): a
// navigation action by the likeliest other of MoveAhead, RotateLeft and
// RotateRight (the recovery rule's choice), an interaction by the likeliest
// other action, in both cases among those not known to fail.
absl::Status ApplyOutcomeMemory(const model::Model& model, StepJob& job, SessionEntry& e)
    ABSL_EXCLUSIVE_LOCKS_REQUIRED(e.mu) {
  const model::ModelConfig& c = model.config();
  const float yaw = job.input.input.agent_yaw_deg;
  const float horizon = job.input.input.camera_horizon_deg;
  if (e.last_action >= 0) {
    if (!job.outcome_reported) {
      e.outcomes.Forget();  // the agent may or may not have moved or taken something
    } else {
      // what the client carried out: its report when it names the action, else the session's choice
      int done = e.last_action;
      for (int a = 0; a < c.num_actions() && job.reported_action != v1::ACTION_UNSPECIFIED; ++a) {
        if (ActionFromName(c.actions[static_cast<size_t>(a)]) == job.reported_action) done = a;
      }
      e.outcomes.Record(c.actions[static_cast<size_t>(done)], e.last_yaw_deg, e.last_horizon_deg,
                        job.last_succeeded, job.last_failure_reason);
    }
  }
  if (!e.avoid_known_failures) return absl::OkStatus();
  const std::string& chosen = c.actions[static_cast<size_t>(job.output.action)];
  const std::string_view why = e.outcomes.KnownFailure(chosen, yaw, horizon);
  if (why.empty()) return absl::OkStatus();
  auto moves = [](std::string_view a) { return a == "MoveAhead" || a == "RotateLeft" || a == "RotateRight"; };
  const bool navigation = moves(chosen) || chosen == "LookUp" || chosen == "LookDown";
  int best = -1;
  for (int a = 0; a < c.num_actions(); ++a) {
    const std::string& name = c.actions[static_cast<size_t>(a)];
    if (a == job.output.action || (navigation && !moves(name)) ||
        !e.outcomes.KnownFailure(name, yaw, horizon).empty()) {
      continue;
    }
    const auto p = [&](int i) { return job.output.action_probs[static_cast<size_t>(i)]; };
    if (best < 0 || p(a) > p(best)) best = a;
  }
  if (best < 0) return absl::OkStatus();  // nothing else to take: the action stands
  if (absl::Status s = model.OverridePreviousAction(e.session, best); !s.ok()) return s;
  job.output.action = best;
  job.known_failure = std::string(why);
  return absl::OkStatus();
}

}  // namespace

void RunStepJobs(const model::Model& model, std::span<StepJob* const> jobs,
                 ServerStatsRecorder* stats) {
  // reused across calls on this thread so that the step path does not allocate
  thread_local std::vector<model::Session*> sessions;
  thread_local std::vector<model::StepInput> inputs;
  thread_local std::vector<model::StepOutput> outputs;
  thread_local std::vector<StepJob*> network;
  thread_local std::vector<SessionEntry*> locked;
  sessions.clear();
  inputs.clear();
  network.clear();
  locked.clear();

  // one global lock order (by address) for the batch's distinct sessions
  for (StepJob* job : jobs) locked.push_back(job->session.get());
  std::sort(locked.begin(), locked.end());
  for (SessionEntry* e : locked) e->mu.Lock();
  for (StepJob* job : jobs) {
    SessionEntry& e = *job->session;
    e.mu.AssertHeld();
    if (job->recover) {
      absl::Time t0 = absl::Now();
      job->status = CheckRecoverable(model, *job, e);
      if (job->status.ok()) job->status = model.Recover(e.session, &job->output, job->recovery);
      if (job->status.ok()) job->output.recovered = true;
      job->model_ms = absl::ToDoubleMilliseconds(absl::Now() - t0);
      job->batch_size = 0;
    } else {
      network.push_back(job);
      sessions.push_back(&e.session);
      inputs.push_back(job->input.input);
    }
  }
  if (!network.empty()) {
    if (outputs.size() < network.size()) outputs.resize(network.size());
    // hand each job's output buffers to the model, keeping their capacity
    for (size_t i = 0; i < network.size(); ++i) std::swap(outputs[i], network[i]->output);
    absl::Time t0 = absl::Now();
    absl::Status s;
    if (network.size() == 1) {
      s = model.Step(*sessions[0], inputs[0], &outputs[0]);
    } else {
      s = model.StepBatch(sessions, inputs, std::span(outputs.data(), network.size()));
    }
    double model_ms = absl::ToDoubleMilliseconds(absl::Now() - t0);
    stats->RecordBatch(static_cast<int>(network.size()), model_ms);
    for (size_t i = 0; i < network.size(); ++i) {
      std::swap(outputs[i], network[i]->output);
      network[i]->status = s;
      network[i]->model_ms = model_ms;
      network[i]->batch_size = static_cast<int>(network.size());
    }
  }
  for (StepJob* job : jobs) {
    SessionEntry& e = *job->session;
    e.mu.AssertHeld();
    if (job->status.ok()) job->status = ApplyOutcomeMemory(model, *job, e);
    if (job->status.ok()) {
      e.last_action = job->output.action;
      e.last_yaw_deg = job->input.input.agent_yaw_deg;
      e.last_horizon_deg = job->input.input.camera_horizon_deg;
    }
    job->session_bytes = static_cast<int64_t>(e.session.bytes() + e.outcomes.bytes());
  }
  for (auto it = locked.rbegin(); it != locked.rend(); ++it) (*it)->mu.Unlock();
}

}  // namespace embert::server
