// Runs a batch of StepJobs against the model: recoveries one by one, network
// steps in one Model::StepBatch (Model::Step for a single one).
#ifndef EMBERT_SERVER_STEP_EXECUTOR_H_
#define EMBERT_SERVER_STEP_EXECUTOR_H_

#include <span>

#include "embert/model/model.h"
#include "embert/server/class_words.h"
#include "embert/server/stats.h"
#include "embert/server/step_batcher.h"

namespace embert::server {

// Fills each job's status, output and session_bytes. The jobs' sessions are
// distinct (the batcher guarantees it). Safe to call from several threads
// with disjoint sessions.
// `words` names the model's tag classes (object grounding).
void RunStepJobs(const model::Model& model, const ClassWords& words, std::span<StepJob* const> jobs,
                 ServerStatsRecorder* stats);

}  // namespace embert::server

#endif  // EMBERT_SERVER_STEP_EXECUTOR_H_
