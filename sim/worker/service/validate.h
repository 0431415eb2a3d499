// Request checks of the Simulator service, run before any state changes.
// Each failure is INVALID_ARGUMENT naming the field, the value and the limit.
#ifndef EMBERT_SIM_WORKER_SERVICE_VALIDATE_H_
#define EMBERT_SIM_WORKER_SERVICE_VALIDATE_H_

#include <cstdint>
#include <optional>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "embert/sim/action.h"
#include "embert/sim/mask.h"
#include "embert/v1/sim.pb.h"

namespace embert::sim_worker {

inline constexpr int kMaxStepsLimit = 1000;
inline constexpr int kMaxFailuresLimit = 1000;
inline constexpr int kMaxIdLength = 64;
inline constexpr int kMaxObjectIdLength = 256;
inline constexpr uint32_t kMaxListLimit = 10000;            // ListTasks of an ALFRED split
inline constexpr uint32_t kMaxGeneratedListLimit = 1000;    // ListTasks of "generated/<split>"
inline constexpr uint32_t kDefaultGeneratedListLimit = 20;  // its limit 0

absl::Status ValidateEpisodeId(const std::string& id);
// split non-empty; an ALFRED split's limit at most kMaxListLimit; a generated
// split's limit at most kMaxGeneratedListLimit, offset 0 (it pages by seed)
// and its last seed, seed + limit - 1, within uint64.
absl::Status ValidateListTasks(const v1::ListTasksRequest& r);
absl::Status ValidateCreateEpisode(const v1::CreateEpisodeRequest& r, int server_idle_timeout_s);

// The checked Act: the simulator's action type and, for a mask, the decoded
// mask (nullopt when none was sent).
struct CheckedAct {
  sim::ActionType type = sim::ActionType::kStop;
  std::optional<sim::PixelMask> mask;
};
absl::StatusOr<CheckedAct> ValidateAct(const v1::ActRequest& r, int width, int height);

// proto Action <-> simulator action (ACTION_UNSPECIFIED has no simulator action)
std::optional<sim::ActionType> FromProtoAction(v1::Action a);
v1::Action ToProtoAction(sim::ActionType a);

}  // namespace embert::sim_worker

#endif  // EMBERT_SIM_WORKER_SERVICE_VALIDATE_H_
