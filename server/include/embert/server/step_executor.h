// Runs a batch of StepJobs: each session's policy says whether its step needs
// the network; those steps run in one Model::StepBatch; then each policy
// decides its step and the decision is applied to the model session. A
// network step whose values are not finite fails with the model's INTERNAL
// status before its policy decides: the model leaves that session as it was,
// and the policy state is not touched either.
#ifndef EMBERT_SERVER_STEP_EXECUTOR_H_
#define EMBERT_SERVER_STEP_EXECUTOR_H_

#include <span>

#include "embert/model/model.h"
#include "embert/server/stats.h"
#include "embert/server/step_batcher.h"

namespace embert::server {

// Fills each job's status, network, output, decision and session_bytes. A job
// whose deadline has passed or whose call was cancelled gets DEADLINE_EXCEEDED
// or CANCELLED and leaves its session untouched. The jobs' sessions are
// distinct (the batcher guarantees it). Safe to call from several threads with
// disjoint sessions.
void RunStepJobs(const model::Model& model, std::span<StepJob* const> jobs, ServerStatsRecorder* stats);

}  // namespace embert::server

#endif  // EMBERT_SERVER_STEP_EXECUTOR_H_
