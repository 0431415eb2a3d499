// Conversion between the wire types (embert.v1) and the model's and the
// policy's types (the panorama's is embert/panorama/panorama.h).
#ifndef EMBERT_SERVER_CONVERT_H_
#define EMBERT_SERVER_CONVERT_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "embert/model/config.h"
#include "embert/model/model.h"
#include "embert/policy/policy.h"
#include "embert/v1/agent.pb.h"

namespace embert::server {

// The wire enum for a model action name ("MoveAhead" -> ACTION_MOVE_AHEAD);
// ACTION_UNSPECIFIED for a name with no enum value.
v1::Action ActionFromName(const std::string& name);

// What a StepRequest reports of the session's previous action. The action,
// when set, becomes the model's index for it: INVALID_ARGUMENT when the model
// has no such action. An unknown failure_reason number reads as kNone, and
// *reason_known (when given) says whether the number was one this server knows.
absl::Status OutcomeFromRequest(const v1::StepRequest& request, const model::ModelConfig& config,
                                policy::Outcome* out, bool* reason_known = nullptr);

// Fills `response` from the network's output and the policy's decision (the
// step, action, object, instruction and revisions are the decision's; the
// probabilities, targets and tensors the network's). `panorama` is the
// request's (for the boxes of chosen detections); `instructions` are the
// session's, "stop." included.
void StepOutputToResponse(const model::StepOutput& out, const policy::Decision& decision,
                          const v1::Panorama& panorama, const model::ModelConfig& config,
                          const std::vector<std::string>& instructions, bool include_tensors,
                          v1::StepResponse* response);

}  // namespace embert::server

#endif  // EMBERT_SERVER_CONVERT_H_
