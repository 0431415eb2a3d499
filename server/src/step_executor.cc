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

int ActionIndex(const model::ModelConfig& config, std::string_view name) {
  auto it = std::find(config.actions.begin(), config.actions.end(), name);
  return it == config.actions.end() ? -1 : static_cast<int>(it - config.actions.begin());
}

// After a step that ran: brings the session's move memory up to the outcome
// the request reported for the session's previous action, then turns a
// MoveAhead into a cell known to be blocked into the likelier turn.
absl::Status ApplyMoveMemory(const model::Model& model, StepJob& job, SessionEntry& e)
    ABSL_EXCLUSIVE_LOCKS_REQUIRED(e.mu) {
  const model::ModelConfig& c = model.config();
  const int move_ahead = ActionIndex(c, "MoveAhead");
  const float yaw = job.input.input.agent_yaw_deg;
  if (e.last_action >= 0) {
    // what the client carried out: its report when it names the action, else the session's choice
    const bool moved = job.reported_action != v1::ACTION_UNSPECIFIED
                           ? job.reported_action == v1::ACTION_MOVE_AHEAD
                           : e.last_action == move_ahead;
    if (!job.outcome_reported) {
      e.moves.Forget();  // the agent may or may not have moved
    } else if (moved) {
      e.moves.RecordMoveAhead(e.last_yaw_deg, job.last_succeeded);
    }
  }
  if (!e.avoid_known_blocked || job.output.action != move_ahead || !e.moves.IsKnownBlocked(yaw)) {
    return absl::OkStatus();
  }
  int turn = -1;
  for (int a : {ActionIndex(c, "RotateLeft"), ActionIndex(c, "RotateRight")}) {
    if (a < 0) continue;
    const auto p = [&](int i) { return job.output.action_probs[static_cast<size_t>(i)]; };
    if (turn < 0 || p(a) > p(turn)) turn = a;
  }
  if (turn < 0) return absl::OkStatus();  // a config without turns: nothing to turn to
  if (absl::Status s = model.OverridePreviousAction(e.session, turn); !s.ok()) return s;
  job.output.action = turn;
  job.avoided_blocked_move = true;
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
    if (job->status.ok()) job->status = ApplyMoveMemory(model, *job, e);
    if (job->status.ok()) {
      e.last_action = job->output.action;
      e.last_yaw_deg = job->input.input.agent_yaw_deg;
    }
    job->session_bytes = static_cast<int64_t>(e.session.bytes() + e.moves.bytes());
  }
  for (auto it = locked.rbegin(); it != locked.rend(); ++it) (*it)->mu.Unlock();
}

}  // namespace embert::server
