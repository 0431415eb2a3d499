// Expert replay: runs expert trajectories by object id and reports success,
// goal conditions and every failure with its reason. Trajectories come from a
// TrajectorySource, which ALFRED import and the procedural generator both
// implement.
#ifndef EMBERT_SIM_REPLAY_H_
#define EMBERT_SIM_REPLAY_H_

#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "embert/sim/action.h"
#include "embert/sim/scene_spec.h"
#include "embert/sim/task.h"

namespace embert::sim {

// One expert step. `target_id` is the object for interactions (the
// receptacle for PutObject); empty for navigation.
struct ExpertStep {
  ActionType type = ActionType::kStop;
  std::string target_id;
  int subgoal = 0;  // index of the high-level subgoal (and instruction) it belongs to
};

// One annotator's language for a task (ALFRED: one turk_annotations.anns entry).
struct Annotation {
  std::string goal;                       // task_desc
  std::vector<std::string> instructions;  // high_descs, one per subgoal
};

// A task with its scene and expert, ready to replay.
struct ReplayEpisode {
  std::string name;  // e.g. "pick_heat_then_place_in_recep-Apple-None-DiningTable-26/trial_..."
  SceneSpec scene;
  TaskSpec task;
  std::vector<ExpertStep> expert;         // without the final Stop
  std::string goal;                       // goal text (ALFRED task_desc)
  std::vector<std::string> instructions;  // one per subgoal (ALFRED high_descs)
  // every annotation, in the source's order (ALFRED import: all turk
  // annotations, the first equal to goal/instructions); may be empty
  std::vector<Annotation> annotations;
};

// Where episodes come from. Load(i) for i in [0, size()).
class TrajectorySource {
 public:
  virtual ~TrajectorySource() = default;
  virtual std::string split() const = 0;
  virtual int size() const = 0;
  virtual absl::StatusOr<ReplayEpisode> Load(int i) const = 0;
};

// A failed step (or a load error, or an unmet goal at the end).
struct ReplayFailure {
  std::string task;    // episode name
  int step = -1;       // index into the expert steps; -1 for load errors
  std::string action;  // action name, "Load" or "Stop"
  std::string reason;  // failure name and message
};

struct ReplayEpisodeResult {
  std::string name;
  TaskType type = TaskType::kPickAndPlaceSimple;
  EpisodeMetrics metrics;
  bool loaded = false;
  std::vector<ReplayFailure> failures;
  long actions = 0;  // steps executed
};

// Replays one episode's expert, then Stop.
ReplayEpisodeResult ReplayExpert(const ReplayEpisode& episode);

// Why an expert step failed, as replays report it: the failure's name and
// message, or that no object has the step's target id (an interaction whose
// target resolved to kNoObject).
std::string ExpertStepFailure(const ExpertStep& s, ObjectHandle target, const ActionResult& r);

struct ReplayReport {
  std::string split;
  std::vector<ReplayEpisodeResult> episodes;
  AggregateMetrics overall;
  AggregateMetrics by_type[kNumTaskTypes];
  std::vector<ReplayFailure> failures;
  long actions = 0;
  double seconds = 0.0;         // wall time of loading + replaying
  double replay_seconds = 0.0;  // wall time of replaying only (world build excluded)
};

// Replays the first `limit` episodes (all if limit <= 0). `progress`, if set,
// is called after each episode with (done, total).
ReplayReport RunReplay(const TrajectorySource& source, int limit = 0,
                       const std::function<void(int, int)>& progress = nullptr);

}  // namespace embert::sim

#endif  // EMBERT_SIM_REPLAY_H_
