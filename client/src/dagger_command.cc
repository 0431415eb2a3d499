// `embert dagger`: DAgger rollouts of embertd's model through embert-sim,
// labelled by the simulator's corrective expert, written as training shards
// (embert-datagen-1, docs/training.md) the way `embert-sim datagen` writes the
// expert's own trajectories: J threads each making whole shards, resumable.
#include <algorithm>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "embert/client/channel.h"
#include "embert/client/command.h"
#include "embert/client/dagger_rollout.h"
#include "embert/client/episode_runner.h"
#include "embert/client/eval_select.h"
#include "embert/datagen/selection.h"
#include "embert/datagen/shard_run.h"

namespace embert::client {
namespace {

struct DaggerFlags {
  std::string split = "train";
  DaemonFlags daemons;
  std::string out;
  std::string policy = "embert";
  double beta = 0.5;
  uint64_t seed = 0;
  int stride = 1;
  int limit = 0;
  int shard_size = 32;
  int jobs = 1;
  bool quiet = false;
  bool include_dev = false;  // --include-dev: train rollouts over dev's trajectories too
};

// the flags' limits, checked before anything is read or written
absl::Status Validate(const DaggerFlags& f) {
  if (f.out.empty()) return absl::InvalidArgumentError("--out is required");
  if (f.split.rfind("generated/", 0) == 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("--split \"", f.split, "\": rollouts run ALFRED splits only"));
  }
  if (absl::Status s = datagen::CheckIncludeDev(f.split, f.include_dev); !s.ok()) return s;
  if (!(f.beta >= 0.0 && f.beta <= 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat("--beta ", f.beta, " is outside [0, 1]"));
  }
  return absl::OkStatus();
}

// what the threads share: the daemons and the selection
struct DaggerRun {
  const DaggerFlags* flags = nullptr;
  Connection connection;
  v1::ListTasksResponse listed;
  std::vector<int> selection;  // indices into `listed`
};

// trajectory i of the selection: one annotation per trajectory in turn, the
// coin flips seeded per trajectory
absl::Status MakeRollout(const DaggerRun& run, int i, datagen::TrajectoryRecord* out, std::string* name) {
  const int listed_index = run.selection[static_cast<size_t>(i)];
  const v1::TaskInfo& task = run.listed.tasks(listed_index);
  const DaggerFlags& f = *run.flags;
  RolloutOptions o;
  o.task = TaskRefString(task.ref());
  o.annotation = i % std::max(1, static_cast<int>(task.num_annotations()));
  o.policy = f.policy;
  o.beta = f.beta;
  o.seed = f.seed * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(listed_index);
  const size_t slash = o.task.find('/');
  *name = slash == std::string::npos ? o.task : o.task.substr(slash + 1);
  return RunRollout(run.connection.endpoints, o, out);
}

// the connection, the model's folder and the split's tasks; the error names the flag or daemon
absl::Status Open(const DaggerFlags& f, DaggerRun* run) {
  auto connection = ConnectDaemons(AgentKind::kModel, f.daemons);
  if (!connection.ok()) return connection.status();
  run->connection = *std::move(connection);
  const Endpoints& ep = run->connection.endpoints;
  if (absl::Status s = ListTasks(ep.sim, ep.retry, f.split, "", &run->listed); !s.ok()) return s;
  // ListTasks lists train in sorted order, the order sim::InDevSplit counts in
  run->selection = datagen::SelectTrajectories(
      {f.stride, f.limit, datagen::LeavesOutDev(f.split, f.include_dev)}, run->listed.tasks_size());
  if (run->selection.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("--split ", f.split, " --stride ", f.stride, ": no tasks",
                     run->listed.tasks_size() > 0 ? " but dev's (--include-dev)" : ""));
  }
  return absl::OkStatus();
}

int RunDagger(const DaggerFlags& f) {
  DaggerRun run;
  run.flags = &f;
  absl::Status s = Validate(f);
  if (s.ok()) s = Open(f, &run);
  if (!s.ok()) {
    std::fprintf(stderr, "embert dagger: %s\n", std::string(s.message()).c_str());
    return absl::IsInvalidArgument(s) ? 2 : 1;
  }
  datagen::ManifestParams params;
  params.split = f.split;
  params.shard_size = f.shard_size;
  params.selected = static_cast<int>(run.selection.size());
  params.stride = f.stride;
  params.limit = f.limit;
  params.leaves_out_dev = datagen::LeavesOutDev(f.split, f.include_dev);
  params.policy = {{"model", run.connection.endpoints.model.model_dir},
                   {"beta", f.beta},
                   {"seed", f.seed},
                   {"preset", f.policy}};
  datagen::ShardRunOptions options;
  options.command = "embert dagger";
  options.out = f.out;
  options.jobs = f.jobs;
  options.quiet = f.quiet;
  options.summary_head = absl::StrCat("alfred ", f.split);
  return datagen::RunShards(options, params, [&run]() -> absl::StatusOr<datagen::TrajectoryMaker> {
    return datagen::TrajectoryMaker([&run](int i, datagen::TrajectoryRecord* out, std::string* name) {
      return MakeRollout(run, i, out, name);
    });
  });
}

}  // namespace

void AddDaggerCommand(CLI::App& app, CommandRun* run) {
  auto f = std::make_shared<DaggerFlags>();
  CLI::App* cmd = app.add_subcommand(
      "dagger",
      "DAgger rollouts of embertd's model in embert-sim, labelled by its expert, as training shards");
  cmd->add_option("--split", f->split,
                  "ALFRED split folder of embert-sim's root (train without dev's trajectories), or dev")
      ->capture_default_str();
  cmd->add_flag("--include-dev", f->include_dev, "--split train: keep the development split's trajectories");
  cmd->add_option("--out", f->out, "output folder (manifest.json, shard-KKKKK.safetensors)")->required();
  cmd->add_option("--policy", f->policy, "the sessions' policy preset: embert, guided, network")
      ->capture_default_str();
  cmd->add_option("--beta", f->beta, "probability that a step carries out the expert's label")
      ->capture_default_str();
  cmd->add_option("--seed", f->seed, "seed of the coin flips")->capture_default_str();
  cmd->add_option("--stride", f->stride, "take every K-th task of the split")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  cmd->add_option("--limit", f->limit, "keep the first N tasks after striding (0 = all)")
      ->check(CLI::Range(0, 1000000))
      ->capture_default_str();
  cmd->add_option("--shard-size", f->shard_size, "trajectories per shard")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  cmd->add_option("--jobs", f->jobs, "rollouts run in parallel (whole shards each)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  AddDaemonFlags(cmd, &f->daemons);
  cmd->add_flag("--quiet", f->quiet, "no progress line on stderr");
  cmd->callback([run, f] { *run = [f] { return RunDagger(*f); }; });
}

}  // namespace embert::client
