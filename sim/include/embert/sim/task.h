// ALFRED's 7 task types, their goal conditions and per-episode metrics
// (DESIGN §4). Classes match exactly: a Pot is never a Potato.
#ifndef EMBERT_SIM_TASK_H_
#define EMBERT_SIM_TASK_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "embert/sim/object_class.h"
#include "embert/sim/world.h"

namespace embert::sim {

enum class TaskType : uint8_t {
  kPickAndPlaceSimple,
  kPickTwoObjAndPlace,
  kLookAtObjInLight,
  kPickCleanThenPlaceInRecep,
  kPickHeatThenPlaceInRecep,
  kPickCoolThenPlaceInRecep,
  kPickAndPlaceWithMovableRecep,
};
inline constexpr int kNumTaskTypes = 7;

// ALFRED's name ("pick_and_place_simple").
const char* TaskTypeName(TaskType t);
absl::StatusOr<TaskType> TaskTypeFromName(absl::string_view name);

// A task: ALFRED's pddl_params with classes resolved.
struct TaskSpec {
  TaskType type = TaskType::kPickAndPlaceSimple;
  ObjectClass object = ObjectClass::kNone;  // object_target (the whole class, e.g. Apple)
  ObjectClass parent = ObjectClass::kNone;  // parent_target (unused by look_at_obj_in_light)
  ObjectClass toggle = ObjectClass::kNone;  // toggle_target (look_at_obj_in_light)
  ObjectClass mrecep = ObjectClass::kNone;  // mrecep_target (with_movable_recep)
  bool sliced = false;                      // object_sliced: the goal is about its slices

  // The class the goal's object conditions are about: the slice class if sliced.
  ObjectClass target_class() const;
  // InvalidArgument naming the missing or wrong field for this type.
  absl::Status Validate() const;
};

// Goal conditions met out of total, as ALFRED counts them.
struct GoalStatus {
  int met = 0;
  int total = 1;
  bool success() const { return met == total; }
};

// Evaluates the task's goal conditions in the world's current state.
// Counts per type: pick_and_place_simple 1, pick_two_obj_and_place 2,
// look_at_obj_in_light 2, clean/heat/cool 3, with_movable_recep 3; a sliced
// task adds 1 (some piece of the sliced class exists).
GoalStatus EvaluateGoal(const TaskSpec& task, const World& world);

// One finished episode.
struct EpisodeMetrics {
  bool success = false;
  int goal_met = 0;
  int goal_total = 1;
  int path_length = 0;    // steps taken, failed ones included, Stop excluded
  int expert_length = 0;  // L*: the expert's number of steps
};

// ALFRED's aggregates over episodes (all 0 for an empty list):
//   SR = mean success; GC = Σ met / Σ total;
//   PLW-SR = Σ s·min(1, L*/t)·L* / Σ L*;  PLW-GC = Σ (met/total)·min(1, L*/t)·L* / Σ L*.
struct AggregateMetrics {
  int episodes = 0;
  double success_rate = 0.0;
  double gc_rate = 0.0;
  double plw_sr = 0.0;
  double plw_gc = 0.0;
};
AggregateMetrics Aggregate(const std::vector<EpisodeMetrics>& episodes);

}  // namespace embert::sim

#endif  // EMBERT_SIM_TASK_H_
