// embert-sim generate: writes procedural tasks as ALFRED traj_data.json files.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include "commands.h"
#include "embert/sim/procgen/generate.h"

namespace embert::sim_worker {
namespace {

struct GenerateFlags {
  std::string split = "train";
  int count = 100;
  uint64_t seed = 0;
  std::string out;
  bool quiet = false;
};

int RunGenerateCommand(const GenerateFlags& f) {
  auto split = sim::procgen::SplitFromName(f.split);
  if (!split.ok()) {
    std::fprintf(stderr, "generate: --split: %s\n", std::string(split.status().message()).c_str());
    return 2;
  }
  namespace fs = std::filesystem;
  const auto t0 = std::chrono::steady_clock::now();
  sim::procgen::GenerateStats stats;
  int by_type[sim::kNumTaskTypes] = {};
  // the folder layout of ALFRED's json_2.1.0: <split>/<task>/<trial>/traj_data.json
  const fs::path root = fs::path(f.out) / f.split;
  for (int i = 0; i < f.count; ++i) {
    auto task = sim::procgen::GenerateTask(*split, f.seed, i, &stats);
    if (!task.ok()) {
      std::fprintf(stderr, "generate: task %d: %s\n", i, std::string(task.status().message()).c_str());
      return 1;
    }
    const fs::path dir = root / task->Name();
    std::error_code ec;
    fs::create_directories(dir, ec);
    std::ofstream out(dir / "traj_data.json", std::ios::binary);
    out << sim::procgen::ToTrajJson(*task);
    if (ec || !out) {
      std::fprintf(stderr, "generate: cannot write %s\n", (dir / "traj_data.json").c_str());
      return 1;
    }
    ++by_type[static_cast<int>(task->task.type)];
    if (!f.quiet && ((i + 1) % 250 == 0 || i + 1 == f.count)) {
      std::fprintf(stderr, "\rgenerated %d/%d", i + 1, f.count);
      if (i + 1 == f.count) std::fputc('\n', stderr);
    }
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("%-36s %8s\n", "task type", "tasks");
  for (int t = 0; t < sim::kNumTaskTypes; ++t) {
    std::printf("%-36s %8d\n", sim::TaskTypeName(static_cast<sim::TaskType>(t)), by_type[t]);
  }
  std::printf("%d tasks in %s (%d tries: %d discarded by the sampler, %d by the expert) in %.2f s\n",
              stats.tasks, root.c_str(), stats.tries, stats.sample_failures, stats.expert_failures, secs);
  return 0;
}

}  // namespace

void AddGenerateCommand(CLI::App& app, int* exit_code) {
  auto flags = std::make_shared<GenerateFlags>();
  CLI::App* cmd = app.add_subcommand("generate", "write procedural tasks as ALFRED traj_data.json");
  cmd->add_option("--split", flags->split, "train, valid_seen or valid_unseen (held-out layouts)")
      ->capture_default_str();
  cmd->add_option("--count", flags->count, "number of tasks")
      ->check(CLI::Range(0, 1000000))
      ->capture_default_str();
  cmd->add_option("--seed", flags->seed, "generation seed")->capture_default_str();
  cmd->add_option("--out", flags->out,
                  "output folder (tasks go to OUT/<split>/<task>/<trial>/traj_data.json)")
      ->required();
  cmd->add_flag("--quiet", flags->quiet, "no progress line");
  cmd->callback([flags, exit_code] { *exit_code = RunGenerateCommand(*flags); });
}

}  // namespace embert::sim_worker
