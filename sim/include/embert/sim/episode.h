// Episode: one task in one world with ALFRED's limits (DESIGN §4): it ends on
// Stop, after 1000 steps, or at the 10th failed step.
#ifndef EMBERT_SIM_EPISODE_H_
#define EMBERT_SIM_EPISODE_H_

#include <memory>

#include "absl/status/statusor.h"
#include "embert/sim/scene_spec.h"
#include "embert/sim/task.h"
#include "embert/sim/world.h"

namespace embert::sim {

struct EpisodeOptions {
  int max_steps = 1000;
  int max_failures = 10;
  int expert_length = 0;  // L* of the task, for path-length weighting
};

// The outcome of one step.
struct StepOutcome {
  ActionResult result;
  bool done = false;  // Stop, step limit or failure limit reached
};

class Episode {
 public:
  // Builds the world and checks the task. Nothing is kept on error.
  static absl::StatusOr<std::unique_ptr<Episode>> Create(const SceneSpec& scene, const TaskSpec& task,
                                                         const EpisodeOptions& options = {});

  // Executes `action` unless the episode is over (then kEpisodeOver, no step
  // counted). Stop ends the episode and is not counted as a step.
  StepOutcome Step(const Action& action);

  bool done() const { return done_; }
  int steps() const { return steps_; }
  int failures() const { return failures_; }
  World& world() { return *world_; }
  const World& world() const { return *world_; }
  const TaskSpec& task() const { return task_; }
  // Goal conditions in the current state.
  GoalStatus Goal() const { return EvaluateGoal(task_, *world_); }
  // The episode's metrics, with the goal evaluated now.
  EpisodeMetrics Metrics() const;

 private:
  Episode() = default;
  std::unique_ptr<World> world_;
  TaskSpec task_;
  EpisodeOptions options_;
  int steps_ = 0;
  int failures_ = 0;
  bool done_ = false;
};

}  // namespace embert::sim

#endif  // EMBERT_SIM_EPISODE_H_
