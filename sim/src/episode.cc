// Episode limits and metrics.
#include "embert/sim/episode.h"

#include <utility>

namespace embert::sim {

absl::StatusOr<std::unique_ptr<Episode>> Episode::Create(const SceneSpec& scene, const TaskSpec& task,
                                                         const EpisodeOptions& options) {
  if (absl::Status s = task.Validate(); !s.ok()) return s;
  if (options.max_steps <= 0 || options.max_failures <= 0) {
    return absl::InvalidArgumentError("episode max_steps and max_failures must be > 0");
  }
  auto world = World::Create(scene);
  if (!world.ok()) return world.status();
  std::unique_ptr<Episode> e(new Episode());
  e->world_ = std::move(*world);
  e->task_ = task;
  e->options_ = options;
  return e;
}

StepOutcome Episode::Step(const Action& action) {
  StepOutcome out;
  if (done_) {
    out.result.reason = FailureReason::kEpisodeOver;
    out.result.message = "the episode is over";
    out.done = true;
    return out;
  }
  if (action.type == ActionType::kStop) {
    done_ = true;
    out.result = world_->Act(action);
    out.done = true;
    return out;
  }
  out.result = world_->Act(action);
  ++steps_;
  failures_ += !out.result.success;
  done_ = steps_ >= options_.max_steps || failures_ >= options_.max_failures;
  out.done = done_;
  return out;
}

EpisodeMetrics Episode::Metrics() const {
  const GoalStatus g = Goal();
  EpisodeMetrics m;
  m.success = g.success();
  m.goal_met = g.met;
  m.goal_total = g.total;
  m.path_length = steps_;
  m.expert_length = options_.expert_length;
  return m;
}

}  // namespace embert::sim
