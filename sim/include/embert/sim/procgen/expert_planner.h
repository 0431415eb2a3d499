// The procedural expert: plays the task's interaction recipe (ALFRED's, per
// task type) in a World built from the scene, reaching each interaction pose
// by A* (Navigator) and checking every target with the World's own
// visibility rule before acting. Produces ALFRED's high-level plan and the
// low-level actions, each tagged with the index of its subgoal.
#ifndef EMBERT_SIM_PROCGEN_EXPERT_PLANNER_H_
#define EMBERT_SIM_PROCGEN_EXPERT_PLANNER_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "embert/sim/action.h"
#include "embert/sim/procgen/task_sampler.h"
#include "embert/sim/replay.h"
#include "embert/sim/scene_spec.h"
#include "embert/sim/task.h"

namespace embert::sim::procgen {

// ALFRED's high-level actions (plan.high_pddl[].discrete_action.action).
enum class SubgoalType : uint8_t {
  kGotoLocation,
  kPickupObject,
  kPutObject,
  kHeatObject,
  kCoolObject,
  kCleanObject,
  kSliceObject,
  kToggleObject,
  kNoOp,
};
const char* SubgoalName(SubgoalType t);
absl::StatusOr<SubgoalType> SubgoalFromName(absl::string_view name);

// One low-level action. object_id is the interaction's target (the receptacle
// for PutObject); held_id is the object a PutObject puts (ALFRED's objectId).
struct LowAction {
  ActionType type = ActionType::kStop;
  std::string object_id;
  std::string held_id;
  int high_idx = 0;
};

// One subgoal with what the language templates need to describe it.
struct Subgoal {
  SubgoalType type = SubgoalType::kNoOp;
  std::vector<ObjectClass> args;  // ALFRED's discrete args (the object, then the receptacle)
  std::string object_id;          // planner_action.objectId
  std::string receptacle_id;      // planner_action.receptacleObjectId (Put; the appliance of Heat/Cool/Clean)
  std::string place_id;           // Goto: the furniture walked to; Pickup: where the object lay
  AgentPose start;                // agent pose before its first low action
  AgentPose end;                  // and after its last
};

struct ExpertPlan {
  std::vector<Subgoal> high;  // ends with NoOp
  std::vector<LowAction> low;
  int replans = 0;  // viewing poses the World rejected and the expert replaced
};

// Plans and executes the expert for `task` bound to `bindings` in a fresh
// World of `scene`. FailedPrecondition naming the step if a target cannot be
// reached or an action fails; Internal if the goal is not met at the end.
absl::StatusOr<ExpertPlan> PlanExpert(const SceneSpec& scene, const TaskSpec& task,
                                      const TaskBindings& bindings);

// The expert as the core's replay consumes it (one ExpertStep per low action).
std::vector<ExpertStep> ToExpertSteps(const ExpertPlan& plan);

}  // namespace embert::sim::procgen

#endif  // EMBERT_SIM_PROCGEN_EXPERT_PLANNER_H_
