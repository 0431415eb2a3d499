// DAgger rollouts (docs/training.md): a session of embertd (the policy: the
// model through a policy preset) proposes an action at every step of an
// embert-sim episode; a navigation proposal is carried out with probability
// 1 - beta during the first free steps, anything else the simulator's
// corrective expert's label (GetExpertAction). Every state is recorded with
// that label as a training trajectory (embert/datagen/shard.h). The calls are
// the episode loop's (episode_loop.h), as `embert eval` makes them.
#ifndef EMBERT_CLIENT_DAGGER_ROLLOUT_H_
#define EMBERT_CLIENT_DAGGER_ROLLOUT_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "embert/client/episode_runner.h"
#include "embert/datagen/shard.h"

namespace embert::client {

struct RolloutOptions {
  std::string task;    // "<split>/<task>/<trial>"
  int annotation = 0;  // the one the session gets and the record keeps
  std::string policy;  // the session's preset ("" for the server's default)
  double beta = 0.5;   // probability that a step carries out the expert's label
  uint64_t seed = 0;   // of the coin flips (std::mt19937_64)
  int free_steps = 0;  // after this many steps the expert alone (0: 2 x expert length + 20)
};

// Runs one rollout into *out (cleared first). FailedPrecondition, saying
// which step and why, when the trajectory is to be dropped: the expert's
// plan fails in this simulator, an action of the expert fails, the rollout
// does not end within free steps + 4 x expert length + 100 steps (nor the
// simulator's 1000), the goal is not met, or the annotation does not have one
// instruction per subgoal. Other errors are the daemons' (NamedStatus).
absl::Status RunRollout(const Endpoints& endpoints, const RolloutOptions& options,
                        datagen::TrajectoryRecord* out);

}  // namespace embert::client

#endif  // EMBERT_CLIENT_DAGGER_ROLLOUT_H_
