// Procedural task generation: layout, task, scene, expert, language.
#include "embert/sim/procgen/generate.h"

#include <cstdio>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "embert/sim/procgen/expert_planner.h"
#include "embert/sim/procgen/language.h"
#include "embert/sim/procgen/scene_generator.h"
#include "embert/sim/procgen/task_sampler.h"
#include "geometry.h"

namespace embert::sim::procgen {

void GenerateStats::Add(const GenerateStats& o) {
  tasks += o.tasks;
  tries += o.tries;
  sample_failures += o.sample_failures;
  expert_failures += o.expert_failures;
  replans += o.replans;
  expert_errors.insert(expert_errors.end(), o.expert_errors.begin(), o.expert_errors.end());
}

absl::StatusOr<GeneratedTask> GenerateTask(Split split, uint64_t seed, int index, GenerateStats* stats) {
  GenerateStats local;
  const TaskType type = static_cast<TaskType>(index % kNumTaskTypes);
  const std::vector<RoomKind> kinds = RoomKindsFor(type);
  const uint64_t base =
      MixSeed(MixSeed(seed, static_cast<uint64_t>(split) + 0x73706c6974ull), static_cast<uint64_t>(index));
  absl::Status last;
  for (int attempt = 0; attempt < 64; ++attempt) {
    ++local.tries;
    const uint64_t s = MixSeed(base, static_cast<uint64_t>(attempt));
    Rng rng(s);
    LayoutId layout{rng.Pick(kinds), 0};
    layout.index = split == Split::kValidUnseen ? kTrainLayouts + rng.Int(0, kHeldOutLayouts - 1)
                                                : rng.Int(0, kTrainLayouts - 1);
    absl::StatusOr<SceneSpec> furniture = GenerateLayout(layout);
    absl::StatusOr<SampledTask> sampled = furniture.ok() ? SampleTask(type, layout, *furniture, s)
                                                         : absl::StatusOr<SampledTask>(furniture.status());
    absl::StatusOr<SceneSpec> scene =
        sampled.ok() ? GenerateScene(sampled->request) : absl::StatusOr<SceneSpec>(sampled.status());
    absl::StatusOr<TaskBindings> bindings =
        scene.ok() ? BindTask(sampled->task, *scene, s) : absl::StatusOr<TaskBindings>(scene.status());
    if (!bindings.ok()) {
      ++local.sample_failures;
      last = bindings.status();
      continue;
    }
    absl::StatusOr<ExpertPlan> plan = PlanExpert(*scene, sampled->task, *bindings);
    if (!plan.ok()) {
      ++local.expert_failures;
      last = plan.status();
      local.expert_errors.push_back(
          absl::StrCat(TaskTypeName(type), " ", LayoutName(layout), ": ", last.message()));
      continue;
    }
    GeneratedTask t;
    char id[64];
    std::snprintf(id, sizeof(id), "trial_proc_%s_%llu_%06d", SplitName(split),
                  static_cast<unsigned long long>(seed), index);
    t.task_id = id;
    t.split = split;
    t.layout = layout;
    t.seed = seed;
    t.index = index;
    t.scene = *std::move(scene);
    t.task = sampled->task;
    t.bindings = *std::move(bindings);
    t.expert = *std::move(plan);
    t.annotations = DescribeTask(t.scene, t.task, t.expert, MixSeed(s, 0x6c616e67ull));
    local.replans += t.expert.replans;
    local.tasks = 1;
    if (stats != nullptr) stats->Add(local);
    return t;
  }
  if (stats != nullptr) stats->Add(local);
  return absl::InternalError(absl::StrCat("no ", TaskTypeName(type), " task for ", SplitName(split),
                                          " index ", index, " after 64 tries; last: ", last.message()));
}

absl::StatusOr<GeneratedTask> GenerateTaskFromSpec(Split split, uint64_t seed, const TaskType* type) {
  const int index = type != nullptr ? static_cast<int>(*type) : static_cast<int>(seed % kNumTaskTypes);
  if (index < 0 || index >= kNumTaskTypes) return absl::InvalidArgumentError("task type is out of range");
  return GenerateTask(split, seed, index);
}

absl::StatusOr<std::vector<GeneratedTask>> GenerateTasks(Split split, int count, uint64_t seed,
                                                         GenerateStats* stats) {
  if (count < 0 || count > 1000000) {
    return absl::InvalidArgumentError(absl::StrCat("count ", count, " is outside [0, 1000000]"));
  }
  std::vector<GeneratedTask> out;
  out.reserve(static_cast<size_t>(count));
  for (int i = 0; i < count; ++i) {
    absl::StatusOr<GeneratedTask> t = GenerateTask(split, seed, i, stats);
    if (!t.ok()) return t.status();
    out.push_back(*std::move(t));
  }
  return out;
}

absl::StatusOr<ReplayEpisode> GeneratedSource::Load(int i) const {
  if (i < 0 || i >= count_)
    return absl::OutOfRangeError(absl::StrCat("episode ", i, " is outside [0, ", count_, ")"));
  absl::StatusOr<GeneratedTask> t = GenerateTask(split_, seed_, i);
  if (!t.ok()) return t.status();
  return ToReplayEpisode(*t);
}

}  // namespace embert::sim::procgen
