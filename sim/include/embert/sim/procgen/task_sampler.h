// The task sampler: draws one of ALFRED's 7 task types (and sliced variants)
// whose targets exist in the scene and are solvable (heat needs a Microwave,
// cool a Fridge, clean a SinkBasin with a Faucet, look_at_obj_in_light a
// DeskLamp or FloorLamp, a movable receptacle a Bowl/Plate/Box/...), then
// binds it to object instances of a generated scene.
#ifndef EMBERT_SIM_PROCGEN_TASK_SAMPLER_H_
#define EMBERT_SIM_PROCGEN_TASK_SAMPLER_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "embert/sim/procgen/room.h"
#include "embert/sim/procgen/scene_generator.h"
#include "embert/sim/scene_spec.h"
#include "embert/sim/task.h"

namespace embert::sim::procgen {

// The instance ids the expert works with (all ids of the scene's SceneSpec).
struct TaskBindings {
  std::vector<std::string> objects;  // 1, or 2 for pick_two_obj_and_place (wholes when sliced)
  std::string parent;                // target receptacle instance ("" for look_at_obj_in_light)
  std::string mrecep;                // movable receptacle instance
  std::string toggle;                // lamp instance
  std::string appliance;             // the Microwave, Fridge or SinkBasin of heat / cool / clean
  std::string faucet;                // the Faucet that runs into that SinkBasin
  std::string knife;                 // Knife / ButterKnife when sliced
};

// The room kinds in which tasks of `type` can be generated.
std::vector<RoomKind> RoomKindsFor(TaskType type);

// A task of `type` drawn for the furniture of `layout` (a GenerateLayout
// result) from `seed`, and the scene request that puts its objects in place.
// FailedPrecondition if the layout cannot host a task of that type.
struct SampledTask {
  TaskSpec task;
  SceneRequest request;
};
absl::StatusOr<SampledTask> SampleTask(TaskType type, const LayoutId& layout_id, const SceneSpec& layout,
                                       uint64_t seed);

// Binds `task` to instances of `scene` (the GenerateScene result of the
// sampled request): the target objects away from the target receptacle, the
// receptacle nearest to them, the appliance, lamp, knife. FailedPrecondition
// if some instance is missing.
absl::StatusOr<TaskBindings> BindTask(const TaskSpec& task, const SceneSpec& scene, uint64_t seed);

}  // namespace embert::sim::procgen

#endif  // EMBERT_SIM_PROCGEN_TASK_SAMPLER_H_
