// Expert replay and its report.
#include "embert/sim/replay.h"

#include <chrono>
#include <utility>

#include "absl/strings/str_cat.h"
#include "embert/sim/episode.h"

namespace embert::sim {

std::string ExpertStepFailure(const ExpertStep& s, ObjectHandle target, const ActionResult& r) {
  if (IsInteraction(s.type) && target == kNoObject) {
    return absl::StrCat("unknown_object: no object has id \"", s.target_id, "\"");
  }
  std::string why = FailureName(r.reason);
  if (!r.message.empty()) absl::StrAppend(&why, ": ", r.message);
  return why;
}

ReplayEpisodeResult ReplayExpert(const ReplayEpisode& episode) {
  ReplayEpisodeResult out;
  out.name = episode.name;
  out.type = episode.task.type;
  EpisodeOptions options;
  options.expert_length = static_cast<int>(episode.expert.size());
  auto ep = Episode::Create(episode.scene, episode.task, options);
  if (!ep.ok()) {
    out.failures.push_back({episode.name, -1, "Load", std::string(ep.status().message())});
    return out;
  }
  out.loaded = true;
  Episode& e = **ep;
  for (size_t i = 0; i < episode.expert.size() && !e.done(); ++i) {
    const ExpertStep& s = episode.expert[i];
    Action a;
    a.type = s.type;
    if (IsInteraction(s.type)) a.object = e.world().FindById(s.target_id);
    StepOutcome r = e.Step(a);
    ++out.actions;
    if (!r.result.success) {
      out.failures.push_back(
          {episode.name, static_cast<int>(i), ActionName(s.type), ExpertStepFailure(s, a.object, r.result)});
    }
  }
  e.Step(Action{ActionType::kStop});
  out.metrics = e.Metrics();
  if (!out.metrics.success) {
    out.failures.push_back(
        {episode.name, static_cast<int>(episode.expert.size()), "Stop",
         absl::StrCat("goal not met: ", out.metrics.goal_met, "/", out.metrics.goal_total, " conditions")});
  }
  return out;
}

ReplayReport RunReplay(const TrajectorySource& source, int limit,
                       const std::function<void(int, int)>& progress) {
  using Clock = std::chrono::steady_clock;
  ReplayReport report;
  report.split = source.split();
  const int n = limit > 0 && limit < source.size() ? limit : source.size();
  const auto t0 = Clock::now();
  std::vector<EpisodeMetrics> all, by_type[kNumTaskTypes];
  for (int i = 0; i < n; ++i) {
    auto ep = source.Load(i);
    ReplayEpisodeResult r;
    if (!ep.ok()) {
      r.name = absl::StrCat(source.split(), "#", i);
      r.failures.push_back({r.name, -1, "Load", std::string(ep.status().message())});
    } else {
      const auto t1 = Clock::now();
      r = ReplayExpert(*ep);
      report.replay_seconds += std::chrono::duration<double>(Clock::now() - t1).count();
    }
    report.actions += r.actions;
    // a trajectory that fails to load counts as a failed episode of its type
    all.push_back(r.metrics);
    by_type[static_cast<int>(r.type)].push_back(r.metrics);
    for (const ReplayFailure& f : r.failures) report.failures.push_back(f);
    report.episodes.push_back(std::move(r));
    if (progress) progress(i + 1, n);
  }
  report.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  report.overall = Aggregate(all);
  for (int t = 0; t < kNumTaskTypes; ++t) report.by_type[t] = Aggregate(by_type[t]);
  return report;
}

}  // namespace embert::sim
