// Procedural task generation end to end: task type, room kind and layout of
// the split, scene, task, expert and language, all from (split, seed, index).
// Task i of a split depends only on (split, seed, i), so a longer run
// extends a shorter one. Task types cycle in ALFRED's order (i mod 7).
#ifndef EMBERT_SIM_PROCGEN_GENERATE_H_
#define EMBERT_SIM_PROCGEN_GENERATE_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "embert/sim/procgen/room.h"
#include "embert/sim/procgen/traj_json.h"
#include "embert/sim/replay.h"

namespace embert::sim::procgen {

// Counts over the tries behind generated tasks (a try draws a layout and a
// task, builds the scene and runs the expert; a failed try is redrawn).
struct GenerateStats {
  int tasks = 0;
  int tries = 0;
  int sample_failures = 0;                 // layout could not host the task type or bind it
  int expert_failures = 0;                 // the expert could not reach the goal: the try is discarded
  int replans = 0;                         // viewing poses the World rejected and the expert replaced
  std::vector<std::string> expert_errors;  // the expert's messages for failed tries, in order
  void Add(const GenerateStats& o);
};

// The index-th task of `split` for `seed`. Internal if 64 tries fail.
absl::StatusOr<GeneratedTask> GenerateTask(Split split, uint64_t seed, int index,
                                           GenerateStats* stats = nullptr);

// The task a (split, seed, optional type) spec names, as the Simulator
// service's GeneratedTaskSpec carries it: GenerateTask(split, seed, i) with
// i = the type's index (0..6), or i = seed mod 7 when `type` is null.
absl::StatusOr<GeneratedTask> GenerateTaskFromSpec(Split split, uint64_t seed, const TaskType* type);

// Tasks 0 .. count-1. InvalidArgument if count is not in [0, 1000000].
absl::StatusOr<std::vector<GeneratedTask>> GenerateTasks(Split split, int count, uint64_t seed,
                                                         GenerateStats* stats = nullptr);

// The procedural tasks as a TrajectorySource for the core's replay
// (`embert-sim replay --generated N --seed S`): Load(i) generates task i.
// Thread-safe: Load keeps no state.
class GeneratedSource : public TrajectorySource {
 public:
  GeneratedSource(Split split, int count, uint64_t seed) : split_(split), count_(count), seed_(seed) {}
  std::string split() const override { return SplitName(split_); }
  int size() const override { return count_; }
  absl::StatusOr<ReplayEpisode> Load(int i) const override;

 private:
  Split split_;
  int count_;
  uint64_t seed_;
};

}  // namespace embert::sim::procgen

#endif  // EMBERT_SIM_PROCGEN_GENERATE_H_
