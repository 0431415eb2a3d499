// Checks of every request field before any state changes (issue 6, item 6).
// Each error is INVALID_ARGUMENT and names the field, the value and the limit,
// e.g. "panorama.views[0].detections[3].box.x2 = 301 is outside [0, 300]".
#ifndef EMBERT_SERVER_VALIDATE_H_
#define EMBERT_SERVER_VALIDATE_H_

#include <string>

#include "absl/status/status.h"
#include "embert/model/config.h"
#include "embert/server/config.h"
#include "embert/v1/agent.pb.h"

namespace embert::server {

// The largest |value| of a detection feature a Step may send: generous for any
// detector's features (embert-sim's are in [-1, 1]), far below what overflows
// the network.
inline constexpr float kMaxFeatureMagnitude = 1e4f;

// The longest policy name, policy option key or value a CreateSession may send.
inline constexpr size_t kMaxPolicyOptionBytes = 64;

// A session id is 32 lower-case hex digits.
absl::Status ValidateSessionId(const std::string& id);

// Goal and instruction counts and lengths, the options' idle timeout, the
// policy name and option keys and values (1 to kMaxPolicyOptionBytes
// printable ASCII bytes), the request size.
absl::Status ValidateCreateSession(const v1::CreateSessionRequest& request, const ServerConfig& config);

// Four views in order, detections per view, feature length, features finite
// with |f| <= kMaxFeatureMagnitude, boxes finite, ordered and inside the
// frame, scores in [0, 1], masks inside the frame, pose angles in range.
absl::Status ValidatePanorama(const v1::Panorama& panorama, const model::ModelConfig& model);

// The whole Step request: size, session id, panorama, last_action_result.
absl::Status ValidateStepRequest(const v1::StepRequest& request, const ServerConfig& config,
                                 const model::ModelConfig& model);

}  // namespace embert::server

#endif  // EMBERT_SERVER_VALIDATE_H_
