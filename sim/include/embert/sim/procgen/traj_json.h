// Procedural tasks as ALFRED traj_data.json. The file carries ALFRED's schema
// (task_id, task_type, pddl_params, scene {floor_plan, scene_num,
// init_action, object_poses, object_toggles, dirty_and_empty, random_seed},
// plan {high_pddl, low_actions}, turk_annotations {anns [{task_desc,
// high_descs, votes}]}) plus a "procgen" block with everything needed to
// rebuild the scene without ALFRED's layout files: the full SceneSpec, the
// task bindings and the subgoals' poses. ALFRED readers ignore the extra key.
// Output is deterministic: the same task gives the same bytes.
#ifndef EMBERT_SIM_PROCGEN_TRAJ_JSON_H_
#define EMBERT_SIM_PROCGEN_TRAJ_JSON_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "embert/sim/procgen/expert_planner.h"
#include "embert/sim/procgen/language.h"
#include "embert/sim/procgen/room.h"
#include "embert/sim/procgen/task_sampler.h"
#include "embert/sim/replay.h"
#include "embert/sim/scene_spec.h"
#include "embert/sim/task.h"

namespace embert::sim::procgen {

// One generated task: scene, task, expert and language.
struct GeneratedTask {
  std::string task_id;  // "trial_proc_train_42_000017"
  Split split = Split::kTrain;
  LayoutId layout;
  uint64_t seed = 0;  // the generation seed (--seed)
  int index = 0;      // position in its split's sequence
  SceneSpec scene;
  TaskSpec task;
  TaskBindings bindings;
  ExpertPlan expert;
  std::vector<Annotation> annotations;

  // ALFRED's folder name: "<task_type>-<Object[Sliced]>-<Mrecep|None>-<Parent|None>-<scene_num>/<task_id>".
  std::string Name() const;
};

// traj_data.json text of `task` (2-space indented, keys sorted).
std::string ToTrajJson(const GeneratedTask& task);

// Reads a file written by ToTrajJson. InvalidArgument naming the field for
// malformed JSON, missing or mistyped fields, unknown classes or actions and
// ids that name no object of the scene.
absl::StatusOr<GeneratedTask> FromTrajJson(absl::string_view json);

// The task as the core's replay takes it: scene, task, expert steps, first annotation.
ReplayEpisode ToReplayEpisode(const GeneratedTask& task);

}  // namespace embert::sim::procgen

#endif  // EMBERT_SIM_PROCGEN_TRAJ_JSON_H_
