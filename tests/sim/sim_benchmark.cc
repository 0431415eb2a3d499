// Simulator core speed without rendering, single thread (issue 4 target:
// >= 20,000 actions/s on replayed ALFRED trajectories).
//   BM_ReplayActions:     expert actions of valid_seen, worlds built outside the timing
//   BM_ReplayWithBuild:   the same, building each episode's world inside the timing
//   BM_Visibility:        IsVisible over every object of a scene
//   BM_CorrectiveExpertCreate: CorrectiveExpert::Create (world build, plan replay,
//                         navigator) for every valid_seen episode: GetExpertAction's first call
//   BM_CorrectiveExpertWayBack: Next off the plan (an A* search back to it), the
//                         agent turned away from the start of every valid_seen episode
#include <benchmark/benchmark.h>

#include <cstdio>
#include <memory>
#include <vector>

#include "embert/sim/alfred.h"
#include "embert/sim/corrective_expert.h"
#include "embert/sim/episode.h"

namespace embert::sim {
namespace {

// the valid_seen episodes with their expert steps resolved to handles
struct Prepared {
  ReplayEpisode episode;
  std::vector<Action> actions;
};

const std::vector<Prepared>& Episodes() {
  static const std::vector<Prepared>* all = [] {
    auto* out = new std::vector<Prepared>();
    auto source = AlfredSource::Create(EMBERT_ALFRED_DIR, "valid_seen");
    if (!source.ok()) return out;
    for (int i = 0; i < (*source)->size(); ++i) {
      auto ep = (*source)->Load(i);
      if (!ep.ok()) continue;
      auto world = World::Create(ep->scene);
      if (!world.ok()) continue;
      Prepared p;
      for (const ExpertStep& s : ep->expert) {
        Action a;
        a.type = s.type;
        // slices do not exist before the slice action: resolve by replaying once
        if (IsInteraction(s.type)) a.object = (*world)->FindById(s.target_id);
        (*world)->Act(a);
        p.actions.push_back(a);
      }
      p.episode = std::move(*ep);
      out->push_back(std::move(p));
    }
    return out;
  }();
  return *all;
}

// true (and the benchmark marked skipped) when the ALFRED copy is missing
bool SkippedWithoutData(const std::vector<Prepared>& eps, benchmark::State& state) {
  if (eps.empty()) state.SkipWithError("no ALFRED valid_seen data");
  return eps.empty();
}

void BM_ReplayActions(benchmark::State& state) {
  const auto& eps = Episodes();
  if (SkippedWithoutData(eps, state)) return;
  std::vector<std::unique_ptr<World>> worlds(eps.size());
  int64_t actions = 0;
  for (auto _ : state) {
    state.PauseTiming();
    for (size_t i = 0; i < eps.size(); ++i) worlds[i] = std::move(*World::Create(eps[i].episode.scene));
    state.ResumeTiming();
    for (size_t i = 0; i < eps.size(); ++i) {
      World& w = *worlds[i];
      for (const Action& a : eps[i].actions) benchmark::DoNotOptimize(w.Act(a).success);
      actions += static_cast<int64_t>(eps[i].actions.size());
    }
  }
  state.counters["actions/s"] = benchmark::Counter(static_cast<double>(actions), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ReplayActions)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ReplayWithBuild(benchmark::State& state) {
  const auto& eps = Episodes();
  if (SkippedWithoutData(eps, state)) return;
  int64_t actions = 0;
  for (auto _ : state) {
    for (const Prepared& p : eps) {
      auto w = World::Create(p.episode.scene);
      for (const Action& a : p.actions) benchmark::DoNotOptimize((*w)->Act(a).success);
      actions += static_cast<int64_t>(p.actions.size());
    }
  }
  state.counters["actions/s"] = benchmark::Counter(static_cast<double>(actions), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ReplayWithBuild)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Visibility(benchmark::State& state) {
  const auto& eps = Episodes();
  if (SkippedWithoutData(eps, state)) return;
  auto w = World::Create(eps[0].episode.scene);
  int64_t queries = 0;
  for (auto _ : state) {
    for (const Object& o : (*w)->objects()) benchmark::DoNotOptimize((*w)->IsVisible(o.handle));
    queries += static_cast<int64_t>((*w)->objects().size());
  }
  state.counters["queries/s"] = benchmark::Counter(static_cast<double>(queries), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Visibility);

void BM_CorrectiveExpertCreate(benchmark::State& state) {
  const auto& eps = Episodes();
  if (SkippedWithoutData(eps, state)) return;
  int64_t made = 0;
  for (auto _ : state) {
    for (const Prepared& p : eps) {
      auto x = CorrectiveExpert::Create(p.episode);
      benchmark::DoNotOptimize(x.ok());
      ++made;
    }
  }
  state.counters["experts/s"] = benchmark::Counter(static_cast<double>(made), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_CorrectiveExpertCreate)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_CorrectiveExpertWayBack(benchmark::State& state) {
  const auto& eps = Episodes();
  if (SkippedWithoutData(eps, state)) return;
  // each episode's expert, and a pose off its plan: the start turned 180 degrees
  std::vector<std::unique_ptr<CorrectiveExpert>> experts;
  std::vector<AgentPose> poses;
  for (const Prepared& p : eps) {
    auto x = CorrectiveExpert::Create(p.episode);
    if (!x.ok()) continue;
    AgentPose pose = p.episode.scene.agent;
    pose.yaw = (pose.yaw + 180) % 360;
    experts.push_back(std::move(*x));
    poses.push_back(pose);
  }
  int64_t answers = 0;
  for (auto _ : state) {
    for (size_t i = 0; i < experts.size(); ++i) benchmark::DoNotOptimize(experts[i]->Next(poses[i]).ok());
    answers += static_cast<int64_t>(experts.size());
  }
  state.counters["answers/s"] = benchmark::Counter(static_cast<double>(answers), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_CorrectiveExpertWayBack)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace embert::sim

BENCHMARK_MAIN();
