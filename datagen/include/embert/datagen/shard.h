// Training shards (format "embert-datagen-1", docs/training.md): trajectories
// step by step as panorama detections and per-step labels, collected into one
// safetensors file per shard. Whoever renders or receives the observations
// fills a TrajectoryRecord; ShardBuilder lays the records out as the file.
//
//   TrajectoryRecord t;           // name, annotations, per-step and per-detection rows
//   SetInstructionEnds(&t);       // once every step is in
//   ShardBuilder shard;
//   shard.Add(t);
//   WriteAtomically(dir / ShardFile(k), shard.Serialize());
#ifndef EMBERT_DATAGEN_SHARD_H_
#define EMBERT_DATAGEN_SHARD_H_

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "embert/sim/replay.h"

namespace embert::datagen {

inline constexpr const char* kDatagenFormat = "embert-datagen-1";
inline constexpr int kViews = 4;         // front, right, back, left
inline constexpr int kFeatureDim = 256;  // the perception's visual features

// One trajectory: per-step labels and per-detection rows. Actions are the
// simulator's ActionType numbers, classes its ObjectClass numbers (the
// manifest's "actions" and "classes" lists).
struct TrajectoryRecord {
  std::string name, task_type;  // name: "<task>/<trial>" for ALFRED
  int scene = -1;               // FloorPlan number, -1 for none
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

// The FloorPlan number of a scene name ("FloorPlan26" -> 26), -1 otherwise.
int SceneNumber(const std::string& scene_name);

// The next-instruction labels: step t ends its instruction when step t + 1
// belongs to a later one (the last step never does).
void SetInstructionEnds(TrajectoryRecord* t);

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

// "shard-KKKKK.safetensors"
std::string ShardFile(int k);

// Writes `bytes` to `path` through a temporary file of this process and a
// rename, so that two runs resuming one folder cannot take each other's file.
absl::Status WriteAtomically(const std::filesystem::path& path, const std::string& bytes);

}  // namespace embert::datagen

#endif  // EMBERT_DATAGEN_SHARD_H_
