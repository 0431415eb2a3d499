// Speed of procedural generation and of replaying its experts (a benchmark, not a test).
#include <vector>

#include "benchmark/benchmark.h"
#include "embert/sim/procgen/generate.h"
#include "embert/sim/replay.h"

namespace embert::sim::procgen {
namespace {

// one iteration = one task: layout, scene, task, expert (with its World) and language
void BM_GenerateTask(benchmark::State& state) {
  int i = 0;
  for (auto _ : state) {
    auto t = GenerateTask(Split::kTrain, 1, i++);
    benchmark::DoNotOptimize(t);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_GenerateTask)->Unit(benchmark::kMicrosecond);

// writing and reading back traj_data.json
void BM_TrajJsonRoundTrip(benchmark::State& state) {
  auto t = GenerateTask(Split::kTrain, 1, 4);
  for (auto _ : state) {
    auto back = FromTrajJson(ToTrajJson(*t));
    benchmark::DoNotOptimize(back);
  }
}
BENCHMARK(BM_TrajJsonRoundTrip)->Unit(benchmark::kMicrosecond);

// the core's replay of 700 generated experts (100 per task type), worlds built inside
void BM_ReplayGenerated(benchmark::State& state) {
  std::vector<ReplayEpisode> episodes;
  long actions = 0;
  for (int i = 0; i < 700; ++i) {
    episodes.push_back(ToReplayEpisode(*GenerateTask(Split::kValidSeen, 5, i)));
    actions += static_cast<long>(episodes.back().expert.size());
  }
  for (auto _ : state) {
    for (const ReplayEpisode& e : episodes) benchmark::DoNotOptimize(ReplayExpert(e));
  }
  state.SetItemsProcessed(state.iterations() * actions);
}
BENCHMARK(BM_ReplayGenerated)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace embert::sim::procgen

BENCHMARK_MAIN();
