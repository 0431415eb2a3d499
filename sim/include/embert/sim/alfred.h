// ALFRED import (DESIGN §4): reads traj_data.json and the per-scene layout
// files of an ALFRED root and rebuilds scene, task, language and expert.
// Kept apart from the World: everything here only produces a SceneSpec,
// a TaskSpec and expert steps.
//
// Layout of an ALFRED root (see data/alfred/README.md):
//   json_2.1.0/<split>/<task>/<trial>/traj_data.json
//   layouts/FloorPlanN-layout.npy     [K, 2] float64 reachable (x, z)
//   layouts/FloorPlanN-openable.json  receptacle id -> [x, z, rotation, horizon]
#ifndef EMBERT_SIM_ALFRED_H_
#define EMBERT_SIM_ALFRED_H_

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/synchronization/mutex.h"
#include "embert/sim/replay.h"
#include "embert/sim/scene_spec.h"

namespace embert::sim {

// The parts of one traj_data.json the simulator uses.
struct AlfredTrajectory {
  std::string task_id;
  std::string task_type;
  std::string object_target, parent_target, toggle_target, mrecep_target;
  bool object_sliced = false;
  int scene_num = 0;
  double init_x = 0, init_y = 0, init_z = 0, init_rotation = 0, init_horizon = 30;
  struct Pose {
    std::string object_name;  // "Apple_50b7389e"
    Vec3 position;
    double yaw = 0;
  };
  std::vector<Pose> object_poses;
  std::vector<std::pair<std::string, bool>> object_toggles;  // objectType, isOn
  bool dirty_and_empty = false;
  struct LowAction {
    std::string action;  // api_action.action
    std::string object_id;
    std::string receptacle_id;
    int high_idx = 0;
  };
  std::vector<LowAction> low_actions;
  std::string goal;                       // first annotation's task_desc
  std::vector<std::string> instructions;  // first annotation's high_descs
  std::vector<Annotation> annotations;    // every turk annotation, in file order
};

// Parses traj_data.json text. InvalidArgument (naming the field) for
// malformed JSON, missing or mistyped fields and oversized lists.
absl::StatusOr<AlfredTrajectory> ParseTrajData(absl::string_view json);

// One scene's layout files.
struct AlfredLayout {
  std::vector<GridCell> reachable;
  struct Receptacle {
    std::string id;
    double x = 0, z = 0, rotation = 0, horizon = 0;  // an interaction pose
  };
  std::vector<Receptacle> receptacles;
};

absl::StatusOr<AlfredLayout> ReadAlfredLayout(const std::string& root, int scene_num);

// An object id "Type|x|y|z" or "Type|x|y|z|Part_N", split.
struct AlfredId {
  std::string type;  // the class of the object named: Part's class if present
  Vec3 position;
  std::string base;  // "Type|x|y|z"
  std::string part;  // "AppleSliced_1", "SinkBasin" or ""
};
absl::StatusOr<AlfredId> ParseAlfredId(absl::string_view id);

// What the import had to reconstruct, for reports.
struct AlfredImportStats {
  int added_cells = 0;      // cells the expert stood on that the layout lacks
  int added_objects = 0;    // objects known only from expert ids
  int skipped_objects = 0;  // poses or receptacles of unknown classes
};

// Rebuilds the episode: free space = layout cells plus the cells the expert's
// own path stands on; receptacles at their ids' positions with per-class
// extents; pickupables at object_poses; other objects named by the expert at
// their ids' positions; parents inferred geometrically; toggles from
// object_toggles; every cleanable object starts soiled. Expert ids are mapped
// to the rebuilt objects by class and position.
absl::StatusOr<ReplayEpisode> BuildAlfredEpisode(const AlfredTrajectory& traj, const AlfredLayout& layout,
                                                 const std::string& name, AlfredImportStats* stats = nullptr);

// The development split "dev" (docs/training.md, "Development split"): not a
// folder but a fixed cut of train, the trajectories at train indices 0, 31,
// 62, ... in sorted path order (213 of the local copy's 6,574). Settings are
// chosen on it; datagen and DAgger rollouts of train leave it out. Its
// trajectories keep their train refs ("train/<task>/<trial>").
inline constexpr char kDevSplit[] = "dev";
inline constexpr char kDevFolder[] = "train";
inline constexpr int kDevStride = 31;

// True if train's `train_index`-th trajectory (sorted path order) is in dev.
inline bool InDevSplit(int train_index) { return train_index % kDevStride == 0; }

// INVALID_ARGUMENT naming `field` and `ref` when the ref "<split>/<task>/<trial>"
// (already checked to be printable folder names) names its split dev: one
// name per trajectory, and dev's are train/...; else OK.
absl::Status RefuseDevRef(absl::string_view field, const std::string& ref);

// The trajectories of one split under an ALFRED root, in sorted path order:
// the split's folder under json_2.1.0, or for kDevSplit its cut of train.
// Load(i) also fills the episode's annotations with all of the file's.
// Layouts are read once per scene and cached (thread-safe).
class AlfredSource : public TrajectorySource {
 public:
  static absl::StatusOr<std::unique_ptr<AlfredSource>> Create(const std::string& root,
                                                              const std::string& split);
  std::string split() const override { return split_; }
  // the folder under json_2.1.0 the paths are in: split(), or "train" for dev
  const std::string& folder() const { return folder_; }
  int size() const override { return static_cast<int>(paths_.size()); }
  absl::StatusOr<ReplayEpisode> Load(int i) const override;
  const std::string& path(int i) const { return paths_[static_cast<size_t>(i)]; }

 private:
  AlfredSource() = default;
  std::string root_, split_, folder_;
  std::vector<std::string> paths_;
  mutable absl::Mutex mu_;
  mutable std::map<int, AlfredLayout> layouts_ ABSL_GUARDED_BY(mu_);
};

// The ALFRED root: $EMBERT_ALFRED_DIR if set, else the source tree's data/alfred.
std::string DefaultAlfredRoot();

// Reads a whole file; NotFound / DataLoss with the path on error.
absl::StatusOr<std::string> ReadTextFile(const std::string& path);

}  // namespace embert::sim

#endif  // EMBERT_SIM_ALFRED_H_
