// Language for procedural tasks: a goal description and one step-by-step
// instruction per subgoal of the expert plan (ALFRED's turk_annotations),
// from templates with variation. Navigation instructions follow the expert's
// path ("turn left and walk to the sink") and name where the destination is
// relative to a neighbouring piece of furniture, as seen from the pose the
// expert ends in ("the counter to the right of the stove").
#ifndef EMBERT_SIM_PROCGEN_LANGUAGE_H_
#define EMBERT_SIM_PROCGEN_LANGUAGE_H_

#include <cstdint>
#include <string>
#include <vector>

#include "embert/sim/object_class.h"
#include "embert/sim/procgen/expert_planner.h"
#include "embert/sim/scene_spec.h"
#include "embert/sim/task.h"

namespace embert::sim::procgen {

// One annotation: high_descs[i] describes plan.high[i] (NoOp excluded).
struct Annotation {
  std::string task_desc;
  std::vector<std::string> high_descs;
};

// The words for a class ("counter" for CounterTop, "sink" for SinkBasin).
std::string ClassWord(ObjectClass cls);

// `count` annotations of the same plan, worded differently (deterministic in seed).
std::vector<Annotation> DescribeTask(const SceneSpec& scene, const TaskSpec& task, const ExpertPlan& plan,
                                     uint64_t seed, int count = 3);

}  // namespace embert::sim::procgen

#endif  // EMBERT_SIM_PROCGEN_LANGUAGE_H_
