// Training shards of `embert-sim datagen` (format "embert-datagen-1", see
// docs/training.md): expert trajectories rendered step by step into
// panoramas, detections and per-step labels, collected into one safetensors
// file per shard.
#ifndef EMBERT_SIM_WORKER_DATAGEN_SHARD_H_
#define EMBERT_SIM_WORKER_DATAGEN_SHARD_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "embert/model/model.h"
#include "embert/policy/policy.h"
#include "embert/sim/episode.h"
#include "embert/sim/render/panorama.h"
#include "embert/sim/render/perception.h"
#include "embert/sim/render/renderer.h"
#include "embert/sim/render/world_scene.h"
#include "embert/sim/replay.h"

namespace embert::sim_worker {

inline constexpr const char* kDatagenFormat = "embert-datagen-1";

// What one datagen thread renders with; the renderer's context is current on
// the thread that created it, so each thread owns one.
struct DatagenRenderer {
  std::unique_ptr<sim::render::Renderer> renderer;
  sim::render::Perception perception;
  sim::render::RenderScene scene;  // reused per step
  sim::render::Panorama panorama;  // reused per step
};

// One rendered trajectory: per-step labels and per-detection rows.
struct TrajectoryRecord {
  std::string name, task_type;
  int scene = -1;
  std::vector<sim::Annotation> annotations;
  // per step [T]
  std::vector<uint8_t> view_counts;  // [T, 4]
  std::vector<uint8_t> action, instr_end;
  std::vector<uint8_t> executed;  // the action carried out: the label's, or the policy's (DAgger)
  std::vector<int16_t> object, nav_object, receptacle, instr;
  std::vector<float> yaw_deg, horizon_deg;
  // per detection [D]
  std::vector<uint16_t> features;  // [D, 256] IEEE half
  std::vector<int16_t> box;        // [D, 4] inclusive pixels
  std::vector<int32_t> area;
  std::vector<uint8_t> cls;
  int steps() const { return static_cast<int>(action.size()); }
  int detections() const { return static_cast<int>(area.size()); }
};

// Replays `episode`'s expert by object id, rendering the panorama before each
// step and after the last (the Stop step), into *out (cleared first).
// FailedPrecondition (the step, the action and why) when the expert fails in
// this simulator or the goal is not met: the trajectory is to be dropped.
// Other errors (rendering, world building) are not the trajectory's fault.
absl::Status RenderTrajectory(const sim::ReplayEpisode& episode, DatagenRenderer& r, TrajectoryRecord* out);

// Renders `episode` driven by a policy (DAgger data): the model in `policy`
// proposes an action at every step; a navigation proposal is carried out with
// probability 1 - policy.beta, anything else the expert's label. Every state
// is labelled by the corrective expert: the expert's own step where the agent
// stands on the expert's path, else the first step of the shortest path back
// to it (to the end of the current navigation run, or to the pose of the next
// interaction). Only `policy.annotation` is kept. FailedPrecondition when the
// expert fails, as RenderTrajectory.
struct PolicyRollout {
  const model::Model* model = nullptr;
  // the rules over the model's choices, as embertd applies them (embert/policy)
  const policy::StepPolicy* policy = nullptr;
  double beta = 0.5;
  int annotation = 0;  // index into the episode's annotations
  uint64_t seed = 0;   // of the coin flips
  int free_steps = 0;  // after this many steps, the expert alone (0: 2 x expert length + 20)
};
absl::Status RenderPolicyTrajectory(const sim::ReplayEpisode& episode, const PolicyRollout& policy,
                                    DatagenRenderer& r, TrajectoryRecord* out);

// Shared by the two renderers (datagen_shard.cc).
// The target of the first interaction after each navigation subgoal, per
// expert step ("" for steps of interaction subgoals); a subgoal is a
// navigation subgoal (ALFRED GotoLocation) when it has no interaction step.
std::vector<std::string> NavigationTargets(const std::vector<sim::ExpertStep>& expert);
// Renders the panorama of the current state into r.panorama and appends its
// detections and the step's labels; `target`: interaction target, `nav`:
// navigation target.
absl::Status RecordStep(const sim::World& world, const sim::render::RoomGeometry& room,
                        sim::ActionType action, sim::ObjectHandle target, sim::ObjectHandle nav, int instr,
                        DatagenRenderer& r, TrajectoryRecord* out);
// Clears *out and takes the episode's name, scene and annotations, checking
// that every annotation has one instruction per subgoal.
absl::Status BeginRecord(const sim::ReplayEpisode& episode, TrajectoryRecord* out);
// Checks the goal is met and sets the next-instruction labels.
absl::Status FinishRecord(const sim::Episode& e, TrajectoryRecord* out);
// The trajectories of one shard, in selection order.
class ShardBuilder {
 public:
  void Add(const TrajectoryRecord& t);
  int trajectories() const { return static_cast<int>(traj_steps_.size()) - 1; }
  int steps() const { return static_cast<int>(action_.size()); }
  int detections() const { return static_cast<int>(area_.size()); }
  // the safetensors bytes of the shard (tensors and __metadata__ of the format)
  std::string Serialize() const;

 private:
  std::vector<int32_t> traj_steps_ = {0}, step_dets_ = {0};
  std::vector<uint8_t> view_counts_, action_, executed_, instr_end_, cls_;
  std::vector<int16_t> object_, nav_object_, receptacle_, instr_, box_;
  std::vector<float> yaw_deg_, horizon_deg_;
  std::vector<uint16_t> features_;
  std::vector<int32_t> area_;
  std::vector<std::string> meta_;  // each trajectory's metadata entry, as JSON
};

}  // namespace embert::sim_worker

#endif  // EMBERT_SIM_WORKER_DATAGEN_SHARD_H_
