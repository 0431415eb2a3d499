// One hosted episode: the simulator's Episode (world, task, limits) of a
// ReplayEpisode (scene, task, language, expert plan), the room geometry the
// renderer draws, the steps carried out (which the corrective expert follows),
// the front view's instance map of the last observation (the frame masks
// refer to) and that observation's panorama (whose unchanged views the next
// one reuses).
// Not thread-safe; the registry hands an episode to one call at a time.
#ifndef EMBERT_SIM_WORKER_SERVICE_EPISODE_H_
#define EMBERT_SIM_WORKER_SERVICE_EPISODE_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "embert/sim/action.h"
#include "embert/sim/corrective_expert.h"
#include "embert/sim/episode.h"
#include "embert/sim/mask.h"
#include "embert/sim/render/panorama_cache.h"
#include "embert/sim/render/world_scene.h"
#include "embert/sim/replay.h"

namespace embert::sim_worker {

struct EpisodeLimits {
  int max_steps = 1000;
  int max_failures = 10;
};

enum class EndReason { kNone, kStop, kMaxSteps, kMaxFailures };

// The result of one Act.
struct StepOutcome {
  sim::ActionResult result;
  std::string target_id;  // resolved interaction target, "" if none
  std::string target_class;
  double target_iou = 0.0;
  bool done = false;
  EndReason end_reason = EndReason::kNone;
};

class Episode {
 public:
  // Builds the world; the error names what in the task was wrong.
  static absl::StatusOr<std::unique_ptr<Episode>> Create(sim::ReplayEpisode task, EpisodeLimits limits);

  // Executes one step. The target is `object_id` when set (oracle/expert),
  // otherwise `mask` resolved against front_instances(). FAILED_PRECONDITION
  // after the episode is done; NOT_FOUND for an unknown object id. A failed
  // action is a normal outcome (result.success false), not an error.
  absl::StatusOr<StepOutcome> Act(sim::ActionType type, const std::string& object_id,
                                  const sim::PixelMask* mask);

  // The corrective expert's action for the current state
  // (sim::CorrectiveExpert, built on the first call): the plan's step where
  // the agent stands where the expert stood, else the first step of the way
  // back to the plan; kStop once the plan is done. FAILED_PRECONDITION once an
  // interaction off the plan has changed the world.
  absl::StatusOr<sim::CorrectiveExpert::Label> ExpertAction();
  // Why the expert's own plan fails in this simulator ("" when it does not,
  // or before the first ExpertAction).
  const std::string& plan_failure() const;

  // ALFRED's metrics for the episode as it stands.
  sim::EpisodeMetrics Metrics() const;
  sim::GoalStatus Goal() const;

  const sim::World& world() const { return episode_->world(); }
  const sim::ReplayEpisode& task() const { return task_; }
  const sim::render::RoomGeometry& room() const { return room_; }
  const EpisodeLimits& limits() const { return limits_; }
  int steps() const { return episode_->steps(); }
  int failures() const { return episode_->failures(); }
  bool done() const { return end_ != EndReason::kNone; }
  EndReason end_reason() const { return end_; }
  // the agent's cells so far, the start included (for the top-down map)
  const std::vector<sim::GridCell>& path() const { return path_; }

  // the instance map of the front view of the latest observation
  sim::InstanceMap& front_instances() { return front_instances_; }
  const sim::InstanceMap& front_instances() const { return front_instances_; }

  // the panorama of the latest observation, reused by the next
  sim::render::PanoramaCache& panorama() { return panorama_; }

 private:
  Episode() = default;

  sim::ReplayEpisode task_;
  EpisodeLimits limits_;
  std::unique_ptr<sim::Episode> episode_;
  sim::render::RoomGeometry room_;
  // the steps carried out that the expert has not followed yet (ExpertAction
  // hands them to it)
  struct Carried {
    sim::AgentPose before, after;
    sim::ActionType type;
    std::string target_id;
    bool success;
  };
  std::vector<Carried> carried_;
  std::unique_ptr<sim::CorrectiveExpert> expert_;
  EndReason end_ = EndReason::kNone;
  std::vector<sim::GridCell> path_;
  sim::InstanceMap front_instances_;
  sim::render::PanoramaCache panorama_;
};

const char* EndReasonName(EndReason r);  // "stop", "max_steps", "max_failures", ""

}  // namespace embert::sim_worker

#endif  // EMBERT_SIM_WORKER_SERVICE_EPISODE_H_
