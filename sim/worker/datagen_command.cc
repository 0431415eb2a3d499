// embert-sim datagen: renders expert trajectories into training shards
// (format "embert-datagen-1", docs/training.md), J threads each rendering
// whole shards, resumable.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "commands.h"
#include "embert/datagen/selection.h"
#include "embert/datagen/shard_run.h"
#include "embert/sim/alfred.h"
#include "embert/sim/procgen/generate.h"
#ifdef EMBERT_WITH_RENDERING
#include "datagen_shard.h"
#include "named_task.h"
#endif

namespace embert::sim_worker {
namespace {

struct DatagenFlags {
  std::string split;
  std::string alfred;
  int generated = 0;
  uint64_t seed = 0;
  std::string out;
  int jobs = 1;
  int limit = 0;
  int stride = 1;
  int shard_size = 32;
  std::string egl = "auto";
  bool quiet = false;
  bool include_dev = false;        // --include-dev: train with the development split's trajectories
  std::vector<std::string> tasks;  // --task: these instead of the split's trajectories
};

// a train run over ALFRED's trajectories leaves dev out unless --include-dev
bool LeavesOutDev(const DatagenFlags& f) {
  return f.generated == 0 && f.tasks.empty() && datagen::LeavesOutDev(f.split, f.include_dev);
}

// the flags' limits, checked before anything is read or written
absl::Status Validate(const DatagenFlags& f) {
  if (f.split != "train" && f.split != "valid_seen" && f.split != "valid_unseen" &&
      f.split != sim::kDevSplit) {
    return absl::InvalidArgumentError(
        absl::StrCat("--split \"", f.split, "\" is not one of train, valid_seen, valid_unseen, dev"));
  }
  if (f.split == sim::kDevSplit && f.generated > 0) {
    return absl::InvalidArgumentError("--split dev: ALFRED's only (a cut of train), not with --generated");
  }
  if (absl::Status s = datagen::CheckIncludeDev(f.split, f.include_dev); !s.ok()) return s;
  if (f.generated == 0 && f.tasks.empty() && f.split == "valid_unseen") {
    return absl::InvalidArgumentError(
        "--split valid_unseen: only with --generated (the ALFRED copy has train and valid_seen)");
  }
  if (f.out.empty()) return absl::InvalidArgumentError("--out is required");
  if (f.jobs < 1 || f.jobs > 64)
    return absl::InvalidArgumentError(absl::StrCat("--jobs ", f.jobs, " is outside [1, 64]"));
  if (f.stride < 1 || f.stride > 1000000) {
    return absl::InvalidArgumentError(absl::StrCat("--stride ", f.stride, " is outside [1, 1000000]"));
  }
  if (f.limit < 0) return absl::InvalidArgumentError(absl::StrCat("--limit ", f.limit, " is negative"));
  if (f.shard_size < 1 || f.shard_size > 100000) {
    return absl::InvalidArgumentError(absl::StrCat("--shard-size ", f.shard_size, " is outside [1, 100000]"));
  }
  if (f.generated < 0 || f.generated > 1000000) {
    return absl::InvalidArgumentError(absl::StrCat("--generated ", f.generated, " is outside [0, 1000000]"));
  }
  if (f.generated > 0 && !f.alfred.empty()) {
    return absl::InvalidArgumentError("--alfred and --generated exclude each other");
  }
  return absl::OkStatus();
}

#ifndef EMBERT_WITH_RENDERING
int RunDatagen(const DatagenFlags& f) {
  (void)Validate;
  std::fprintf(stderr, "datagen %s: this embert-sim was built with EMBERT_WITH_RENDERING=OFF\n",
               f.out.c_str());
  return 2;
}
#else

// what a run reads: the trajectories and the EGL platform
struct DatagenInputs {
  std::unique_ptr<sim::TrajectorySource> source;
  sim::render::EglPlatform platform{};
};

// the trajectories: the --task names, --generated tasks of --split, or ALFRED's split
absl::StatusOr<std::unique_ptr<sim::TrajectorySource> > OpenSource(const DatagenFlags& f) {
  if (!f.tasks.empty()) {
    absl::StatusOr<std::vector<rpc::TaskName> > tasks = ParseTaskNames(f.tasks);
    if (!tasks.ok()) return tasks.status();
    return std::make_unique<NamedTaskSource>(*std::move(tasks), f.alfred);
  }
  if (f.generated > 0) {
    auto split = sim::procgen::SplitFromName(f.split);
    if (!split.ok()) return absl::InvalidArgumentError(absl::StrCat("--split: ", split.status().message()));
    return std::make_unique<sim::procgen::GeneratedSource>(*split, f.generated, f.seed);
  }
  auto alfred = sim::AlfredSource::Create(f.alfred.empty() ? sim::DefaultAlfredRoot() : f.alfred, f.split);
  if (!alfred.ok()) return absl::InvalidArgumentError(absl::StrCat("--alfred: ", alfred.status().message()));
  return std::unique_ptr<sim::TrajectorySource>(std::move(*alfred));
}

// everything the flags name, opened before anything is written; the error
// names the flag
absl::Status OpenInputs(const DatagenFlags& f, DatagenInputs* in) {
  auto source = OpenSource(f);
  if (!source.ok()) return source.status();
  in->source = std::move(*source);
  auto platform = sim::render::ParseEglPlatform(f.egl);
  if (!platform.ok()) return absl::InvalidArgumentError(absl::StrCat("--egl: ", platform.status().message()));
  in->platform = *platform;
  return absl::OkStatus();
}

// a worker's renderer, current on its thread, and the trajectories it renders with it
absl::StatusOr<datagen::TrajectoryMaker> MakeRenderer(const sim::TrajectorySource* source,
                                                      sim::render::EglPlatform platform,
                                                      const std::vector<int>* selection) {
  sim::render::RendererOptions options;
  options.platform = platform;
  auto renderer = sim::render::Renderer::Create(options);
  if (!renderer.ok()) return renderer.status();
  auto r = std::make_shared<DatagenRenderer>();
  r->renderer = std::move(*renderer);
  return datagen::TrajectoryMaker(
      [r, source, selection](int i, datagen::TrajectoryRecord* out, std::string* name) -> absl::Status {
        const int index = (*selection)[static_cast<size_t>(i)];
        auto episode = source->Load(index);
        if (!episode.ok()) {
          *name = absl::StrCat(source->split(), "#", index);
          return absl::FailedPreconditionError(absl::StrCat("load: ", episode.status().message()));
        }
        *name = episode->name;
        return RenderTrajectory(*episode, *r, out);
      });
}

int RunDatagen(const DatagenFlags& f) {
  DatagenInputs in;
  absl::Status opened = Validate(f);
  if (opened.ok()) opened = OpenInputs(f, &in);
  if (!opened.ok()) {
    std::fprintf(stderr, "datagen: %s\n", std::string(opened.message()).c_str());
    return 2;
  }
  const std::vector<int> selection =  // source indices
      datagen::SelectTrajectories({f.stride, f.limit, LeavesOutDev(f)}, in.source->size());
  if (selection.empty()) {
    std::fprintf(stderr, "datagen: --split %s --stride %d selects only dev's trajectories (--include-dev)\n",
                 f.split.c_str(), f.stride);
    return 2;
  }
  datagen::ManifestParams params;
  params.split = f.split;
  params.generated_source = f.generated > 0;
  params.tasks = f.tasks;
  params.shard_size = f.shard_size;
  params.selected = static_cast<int>(selection.size());
  params.stride = f.stride;
  params.limit = f.limit;
  params.leaves_out_dev = LeavesOutDev(f);
  params.generated = f.generated;
  params.seed = f.seed;
  datagen::ShardRunOptions options;
  options.command = "datagen";
  options.out = f.out;
  options.jobs = f.jobs;
  options.quiet = f.quiet;
  options.summary_head = absl::StrCat(f.generated > 0 ? "generated " : "alfred ", f.split);
  const sim::TrajectorySource* source = in.source.get();
  return datagen::RunShards(
      options, params, [source, &in, &selection] { return MakeRenderer(source, in.platform, &selection); });
}
#endif  // EMBERT_WITH_RENDERING

}  // namespace

void AddDatagenCommand(CLI::App& app, int* exit_code) {
  auto f = std::make_shared<DatagenFlags>();
  CLI::App* cmd =
      app.add_subcommand("datagen", "Render expert trajectories into training shards (embert-datagen-1)");
  cmd->add_option("--split", f->split,
                  "train (without dev's trajectories), valid_seen, dev (every 31st of train; ALFRED's only), "
                  "valid_unseen with --generated")
      ->required();
  cmd->add_flag("--include-dev", f->include_dev, "--split train: keep the development split's trajectories");
  cmd->add_option("--alfred", f->alfred, "ALFRED root (default: $EMBERT_ALFRED_DIR or data/alfred)");
  cmd->add_option("--generated", f->generated, "render N procedural tasks of --split instead of ALFRED's");
  cmd->add_option(
         "--task", f->tasks,
         "render this task instead of the split's (repeatable; --split still names the data set): "
         "<split>/<task>/<trial> under --alfred, the path of a trial folder or its traj_data.json, or "
         "generated/<split>/<seed>[/<task_type>]")
      ->excludes("--generated");
  cmd->add_option("--seed", f->seed, "generation seed of --generated")->capture_default_str();
  cmd->add_option("--out", f->out, "output folder (manifest.json, shard-KKKKK.safetensors)")->required();
  cmd->add_option("--jobs", f->jobs, "render threads, each with its own renderer [1, 64]")
      ->capture_default_str();
  cmd->add_option("--limit", f->limit, "keep the first N trajectories after striding (0 = all)")
      ->capture_default_str();
  cmd->add_option("--stride", f->stride, "take every K-th trajectory of the split")->capture_default_str();
  cmd->add_option("--shard-size", f->shard_size, "trajectories per shard")->capture_default_str();
  cmd->add_option("--egl", f->egl, "EGL platform: auto, surfaceless or device")->capture_default_str();
  cmd->add_flag("--quiet", f->quiet, "no progress line on stderr");
  cmd->callback([f, exit_code] { *exit_code = RunDatagen(*f); });
}

}  // namespace embert::sim_worker
