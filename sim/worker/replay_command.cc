// embert-sim replay: replays expert trajectories and reports SR/GC per task type.
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/strings/str_format.h"
#include "commands.h"
#include "embert/sim/alfred.h"
#include "embert/sim/procgen/generate.h"
#include "embert/sim/replay.h"
#include "named_task.h"

namespace embert::sim_worker {
namespace {

struct ReplayFlags {
  std::string split = "valid_seen";
  std::string alfred;
  int limit = 0;
  std::string json_path;
  bool quiet = false;
  int generated = 0;  // procgen: replay this many generated tasks of `split` instead
  uint64_t seed = 0;
  std::vector<std::string> tasks;  // --task: replay these instead of a split
};

nlohmann::json ToJson(const sim::ReplayReport& r) {
  nlohmann::json j;
  j["split"] = r.split;
  j["episodes"] = r.overall.episodes;
  j["success_rate"] = r.overall.success_rate;
  j["gc_rate"] = r.overall.gc_rate;
  j["plw_sr"] = r.overall.plw_sr;
  j["plw_gc"] = r.overall.plw_gc;
  j["actions"] = r.actions;
  j["seconds"] = r.seconds;
  nlohmann::json by = nlohmann::json::object();
  for (int t = 0; t < sim::kNumTaskTypes; ++t) {
    const sim::AggregateMetrics& m = r.by_type[t];
    if (m.episodes == 0) continue;
    by[sim::TaskTypeName(static_cast<sim::TaskType>(t))] = {{"episodes", m.episodes},
                                                            {"success_rate", m.success_rate},
                                                            {"gc_rate", m.gc_rate},
                                                            {"plw_sr", m.plw_sr}};
  }
  j["by_task_type"] = by;
  nlohmann::json failures = nlohmann::json::array();
  for (const sim::ReplayFailure& f : r.failures) {
    failures.push_back({{"task", f.task}, {"step", f.step}, {"action", f.action}, {"reason", f.reason}});
  }
  j["failures"] = failures;
  return j;
}

void PrintTable(const sim::ReplayReport& r) {
  std::printf("%-36s %8s %8s %8s\n", "task type", "episodes", "SR", "GC");
  for (int t = 0; t < sim::kNumTaskTypes; ++t) {
    const sim::AggregateMetrics& m = r.by_type[t];
    if (m.episodes == 0) continue;
    std::printf("%-36s %8d %7.1f%% %7.1f%%\n", sim::TaskTypeName(static_cast<sim::TaskType>(t)), m.episodes,
                100 * m.success_rate, 100 * m.gc_rate);
  }
  std::printf("%-36s %8d %7.1f%% %7.1f%%   PLW-SR %.3f  PLW-GC %.3f\n", "all", r.overall.episodes,
              100 * r.overall.success_rate, 100 * r.overall.gc_rate, r.overall.plw_sr, r.overall.plw_gc);
  std::printf("%ld actions in %.2f s (%.0f actions/s incl. scene building)\n", r.actions, r.seconds,
              r.seconds > 0 ? r.actions / r.seconds : 0.0);
}

int RunReplayCommand(const ReplayFlags& f) {
  const std::string root = f.alfred.empty() ? sim::DefaultAlfredRoot() : f.alfred;
  std::unique_ptr<sim::TrajectorySource> source;
  if (!f.tasks.empty()) {
    absl::StatusOr<std::vector<rpc::TaskName>> tasks = ParseTaskNames(f.tasks);
    if (!tasks.ok()) {
      std::fprintf(stderr, "replay: %s\n", std::string(tasks.status().message()).c_str());
      return 2;
    }
    source = std::make_unique<NamedTaskSource>(*std::move(tasks), f.alfred);
  } else if (f.generated > 0) {
    // procgen: tasks generated from (split, seed), no files involved
    auto split = sim::procgen::SplitFromName(f.split);
    if (!split.ok()) {
      std::fprintf(stderr, "replay: --split: %s\n", std::string(split.status().message()).c_str());
      return 2;
    }
    source = std::make_unique<sim::procgen::GeneratedSource>(*split, f.generated, f.seed);
  } else {
    auto alfred = sim::AlfredSource::Create(root, f.split);
    if (!alfred.ok()) {
      std::fprintf(stderr, "replay: %s\n", std::string(alfred.status().message()).c_str());
      return 2;
    }
    source = std::move(*alfred);
  }
  auto progress = [&](int done, int total) {
    if (!f.quiet && (done % 250 == 0 || done == total)) {
      std::fprintf(stderr, "\rreplayed %d/%d", done, total);
      if (done == total) std::fputc('\n', stderr);
    }
  };
  const sim::ReplayReport report = sim::RunReplay(*source, f.limit, progress);
  PrintTable(report);
  for (const sim::ReplayFailure& fl : report.failures) {
    if (!f.quiet) {
      std::printf("  fail %s step %d %s: %s\n", fl.task.c_str(), fl.step, fl.action.c_str(),
                  fl.reason.c_str());
    }
  }
  if (!f.json_path.empty()) {
    std::ofstream out(f.json_path);
    out << ToJson(report).dump(2) << "\n";
    if (!out) {
      std::fprintf(stderr, "replay: cannot write %s\n", f.json_path.c_str());
      return 1;
    }
  }
  return 0;
}

}  // namespace

void AddReplayCommand(CLI::App& app, int* exit_code) {
  auto flags = std::make_shared<ReplayFlags>();
  CLI::App* cmd = app.add_subcommand("replay", "replay expert trajectories and report SR/GC");
  cmd->add_option("--split", flags->split,
                  "ALFRED split folder under json_2.1.0, or dev (every 31st of train)")
      ->capture_default_str();
  cmd->add_option("--alfred", flags->alfred, "ALFRED root (default: $EMBERT_ALFRED_DIR or data/alfred)");
  cmd->add_option("--limit", flags->limit, "replay only the first N trajectories")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--json", flags->json_path, "write the report as JSON to FILE");
  cmd->add_flag("--quiet", flags->quiet, "print only the table");
  cmd->add_option("--generated", flags->generated,
                  "replay N procedural tasks of --split (train, valid_seen, valid_unseen) instead")
      ->check(CLI::Range(0, 1000000));
  cmd->add_option("--seed", flags->seed, "generation seed of --generated")->capture_default_str();
  cmd->add_option(
         "--task", flags->tasks,
         "replay this task instead of a split (repeatable): <split>/<task>/<trial> under --alfred, the "
         "path of a trial folder or its traj_data.json, or generated/<split>/<seed>[/<task_type>]")
      ->excludes("--generated")
      ->excludes("--split");
  cmd->callback([flags, exit_code] { *exit_code = RunReplayCommand(*flags); });
}

}  // namespace embert::sim_worker
