// embert-sim datagen: renders expert trajectories into training shards
// (format "embert-datagen-1", docs/training.md), J threads each rendering
// whole shards, resumable.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/synchronization/mutex.h"
#include "commands.h"
#include "embert/sim/action.h"
#include "embert/sim/alfred.h"
#include "embert/sim/object_class.h"
#include "embert/sim/procgen/generate.h"
#ifdef EMBERT_WITH_RENDERING
#include "datagen_shard.h"
#include "named_task.h"
#include "embert/model/model.h"
#endif

namespace embert::sim_worker {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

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
  std::string policy;  // a model folder: DAgger rollouts instead of the expert's replay
  double beta = 0.5;
  std::string policy_preset = "embert";  // the rules over the model's choices (embert/policy)
  std::vector<std::string> tasks;        // --task: these instead of the split's trajectories
};

// the flags' limits, checked before anything is read or written
absl::Status Validate(const DatagenFlags& f) {
  if (f.split != "train" && f.split != "valid_seen" && f.split != "valid_unseen") {
    return absl::InvalidArgumentError(
        absl::StrCat("--split \"", f.split, "\" is not one of train, valid_seen, valid_unseen"));
  }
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
  if (!(f.beta >= 0.0 && f.beta <= 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat("--beta ", f.beta, " is outside [0, 1]"));
  }
  if (f.generated > 0 && !f.alfred.empty()) {
    return absl::InvalidArgumentError("--alfred and --generated exclude each other");
  }
  return absl::OkStatus();
}

std::string ShardFile(int k) { return absl::StrFormat("shard-%05d.safetensors", k); }

// writes `text` to `path` through a temporary file and a rename; the
// temporary name is the process's own, so two runs that resume one folder at
// once cannot take each other's file away
absl::Status WriteAtomically(const fs::path& path, const std::string& text) {
  const fs::path tmp = absl::StrCat(path.string(), ".tmp.", getpid());
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) return absl::InternalError(absl::StrCat("cannot write ", tmp.string()));
    f.write(text.data(), static_cast<std::streamsize>(text.size()));
    if (!f) return absl::InternalError(absl::StrCat("short write to ", tmp.string()));
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) return absl::InternalError(absl::StrCat("cannot rename ", tmp.string(), ": ", ec.message()));
  return absl::OkStatus();
}

// the manifest: the run's parameters and the finished shards
class Manifest {
 public:
  Manifest(const DatagenFlags& f, int selected) {
    j_ = {{"format", "embert-datagen-1"},
          {"split", f.split},
          {"source", !f.tasks.empty() ? "tasks" : f.generated > 0 ? "generated" : "alfred"},
          {"tasks", f.tasks},
          {"feature_dim", 256},
          {"image_width", 300},
          {"image_height", 300},
          {"view_yaw_offsets_deg", {0, 90, 180, 270}},
          {"max_detections_per_view", {36, 18, 18, 18}},
          {"shard_size", f.shard_size},
          {"total_trajectories_selected", selected},
          {"selection",
           {{"stride", f.stride},
            {"limit", f.limit},
            {"generated", f.generated},
            {"seed", f.generated > 0 ? f.seed : 0}}}};
    json actions = json::array();
    for (int a = 0; a < sim::kNumActionTypes; ++a)
      actions.push_back(sim::ActionName(static_cast<sim::ActionType>(a)));
    j_["actions"] = actions;
    json classes = json::array();
    for (int c = 0; c < sim::kNumObjectClasses; ++c)
      classes.push_back(sim::ClassName(static_cast<sim::ObjectClass>(c)));
    j_["classes"] = classes;
    if (!f.policy.empty()) {
      j_["policy"] = {{"model", f.policy}, {"beta", f.beta}, {"seed", f.seed}, {"preset", f.policy_preset}};
    }
  }

  // takes over the finished shards of an existing manifest of the same run;
  // FailedPrecondition naming the first field that differs
  absl::Status Resume(const fs::path& path) {
    std::ifstream in(path);
    json old = json::parse(in, nullptr, false);
    if (old.is_discarded() || !old.is_object()) {
      return absl::FailedPreconditionError(
          absl::StrCat(path.string(), " is not a JSON object; delete it or use another --out"));
    }
    for (const char* key : {"format", "split", "source", "shard_size", "total_trajectories_selected",
                            "selection", "actions", "classes", "policy"}) {
      const json mine = j_.value(key, json()), theirs = old.value(key, json());
      if (theirs != mine) {
        return absl::FailedPreconditionError(
            absl::StrCat(path.string(), " was written by another run: \"", key, "\" is ",
                         old.contains(key) ? theirs.dump() : "missing", ", this run's is ",
                         j_.contains(key) ? mine.dump() : "missing", "; use another --out or delete it"));
      }
    }
    for (const json& s : old.value("shards", json::array())) {
      if (!s.contains("index") || !s["index"].is_number_integer()) continue;
      shards_[s["index"].get<int>()] = s;
    }
    for (const json& d : old.value("dropped", json::array())) {
      if (d.contains("shard") && d["shard"].is_number_integer()) dropped_[d["shard"].get<int>()].push_back(d);
    }
    return absl::OkStatus();
  }

  bool Done(int k, const fs::path& dir) const {
    auto it = shards_.find(k);
    return it != shards_.end() && fs::is_regular_file(dir / ShardFile(k));
  }
  const json* Shard(int k) const {
    auto it = shards_.find(k);
    return it == shards_.end() ? nullptr : &it->second;
  }

  void Finish(int k, json entry, std::vector<json> dropped) {
    shards_[k] = std::move(entry);
    dropped_[k] = std::move(dropped);
  }

  std::string Text() const {
    json j = j_;
    json shards = json::array(), dropped = json::array();
    for (const auto& [k, s] : shards_) shards.push_back(s);
    for (const auto& [k, list] : dropped_) {
      if (shards_.count(k) == 0) continue;
      for (const json& d : list) dropped.push_back(d);
    }
    j["shards"] = shards;
    j["dropped"] = dropped;
    return j.dump(1) + "\n";
  }

 private:
  json j_;
  std::map<int, json> shards_;
  std::map<int, std::vector<json>> dropped_;
};

#ifndef EMBERT_WITH_RENDERING
int RunDatagen(const DatagenFlags& f) {
  (void)Validate;
  (void)WriteAtomically;
  std::fprintf(stderr, "datagen %s: this embert-sim was built with EMBERT_WITH_RENDERING=OFF\n",
               f.out.c_str());
  return 2;
}
#else

std::string Duration(double s) {
  if (s < 0 || s > 1e7) return "?";
  const long t = static_cast<long>(s + 0.5);
  return t >= 3600 ? absl::StrFormat("%ldh%02ldm", t / 3600, t / 60 % 60)
                   : absl::StrFormat("%ldm%02lds", t / 60, t % 60);
}

// what the threads share
struct Run {
  const DatagenFlags* flags = nullptr;
  const model::Model* policy = nullptr;       // --policy
  const policy::StepPolicy* rules = nullptr;  // --policy-preset
  const sim::TrajectorySource* source = nullptr;
  std::vector<int> selection;  // source indices
  std::vector<int> pending;    // shard indices to render
  fs::path dir;
  std::atomic<size_t> next{0};
  std::atomic<bool> failed{false};
  std::chrono::steady_clock::time_point start;

  absl::Mutex mu;
  Manifest* manifest ABSL_GUARDED_BY(mu) = nullptr;
  absl::Status error ABSL_GUARDED_BY(mu);
  int shards_done ABSL_GUARDED_BY(mu) = 0;
  long trajectories ABSL_GUARDED_BY(mu) = 0, kept ABSL_GUARDED_BY(mu) = 0, dropped ABSL_GUARDED_BY(mu) = 0;
  long steps ABSL_GUARDED_BY(mu) = 0, detections ABSL_GUARDED_BY(mu) = 0, bytes ABSL_GUARDED_BY(mu) = 0;
  long todo ABSL_GUARDED_BY(mu) = 0;  // trajectories in the pending shards
  double last_print ABSL_GUARDED_BY(mu) = -1;

  double Elapsed() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  void Fail(absl::Status s) {
    absl::MutexLock l(&mu);
    if (error.ok()) error = std::move(s);
    failed = true;
  }
  void Progress(bool force) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu) {
    if (flags->quiet) return;
    const double t = Elapsed();
    if (!force && t - last_print < 1.0) return;
    last_print = t;
    const double rate = t > 0 ? static_cast<double>(trajectories) / t : 0;
    const double eta = rate > 0 ? static_cast<double>(todo - trajectories) / rate : -1;
    std::fprintf(stderr, "\rdatagen: shards %d/%zu, trajectories %ld/%ld (%.2f/s, %ld dropped), ETA %s   ",
                 shards_done, pending.size(), trajectories, todo, rate, dropped, Duration(eta).c_str());
    std::fflush(stderr);
  }
};

// renders shard k: its trajectories, the file (temporary name, then renamed)
// and its manifest entry
absl::Status RenderShard(Run& run, int k, DatagenRenderer& r) {
  const int s = run.flags->shard_size;
  const size_t begin = static_cast<size_t>(k) * static_cast<size_t>(s);
  const size_t end = std::min(run.selection.size(), begin + static_cast<size_t>(s));
  ShardBuilder shard;
  std::vector<json> dropped;
  TrajectoryRecord record;
  for (size_t i = begin; i < end && !run.failed; ++i) {
    auto episode = run.source->Load(run.selection[i]);
    absl::Status st;
    if (!episode.ok()) {
      st = absl::FailedPreconditionError(absl::StrCat("load: ", episode.status().message()));
    } else if (run.policy == nullptr) {
      st = RenderTrajectory(*episode, r, &record);
    } else {
      // one annotation per trajectory, in turn; the coin flips seeded per trajectory
      PolicyRollout p;
      p.model = run.policy;
      p.policy = run.rules;
      p.beta = run.flags->beta;
      p.annotation = static_cast<int>(i % std::max<size_t>(1, episode->annotations.size()));
      p.seed = run.flags->seed * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(run.selection[i]);
      st = RenderPolicyTrajectory(*episode, p, r, &record);
    }
    if (!st.ok() && st.code() != absl::StatusCode::kFailedPrecondition) return st;
    const std::string name =
        episode.ok() ? episode->name : absl::StrCat(run.source->split(), "#", run.selection[i]);
    if (st.ok()) {
      shard.Add(record);
    } else {
      dropped.push_back({{"task", name}, {"reason", std::string(st.message())}, {"shard", k}});
    }
    absl::MutexLock l(&run.mu);
    ++run.trajectories;
    if (st.ok()) {
      ++run.kept;
      run.steps += record.steps();
      run.detections += record.detections();
    } else {
      ++run.dropped;
    }
    run.Progress(false);
  }
  if (run.failed) return absl::OkStatus();
  const std::string bytes = shard.Serialize();
  const fs::path path = run.dir / ShardFile(k);
  if (absl::Status st = WriteAtomically(path, bytes); !st.ok()) return st;
  json entry = {{"file", ShardFile(k)},
                {"index", k},
                {"trajectories", shard.trajectories()},
                {"steps", shard.steps()},
                {"detections", shard.detections()},
                {"dropped", static_cast<int>(dropped.size())},
                {"bytes", bytes.size()}};
  absl::MutexLock l(&run.mu);
  run.manifest->Finish(k, std::move(entry), std::move(dropped));
  run.bytes += static_cast<long>(bytes.size());
  ++run.shards_done;
  run.Progress(true);
  return WriteAtomically(run.dir / "manifest.json", run.manifest->Text());
}

void Worker(Run& run, const sim::render::RendererOptions& options) {
  DatagenRenderer r;
  auto renderer = sim::render::Renderer::Create(options);  // current on this thread
  if (!renderer.ok()) {
    run.Fail(renderer.status());
    return;
  }
  r.renderer = std::move(*renderer);
  while (!run.failed) {
    const size_t i = run.next++;
    if (i >= run.pending.size()) return;
    if (absl::Status s = RenderShard(run, run.pending[i], r); !s.ok()) {
      run.Fail(absl::Status(s.code(), absl::StrCat("shard ", run.pending[i], ": ", s.message())));
    }
  }
}

// what a run reads: the trajectories, the EGL platform, and with --policy the
// model and the rules over its choices
struct DatagenInputs {
  std::unique_ptr<sim::TrajectorySource> source;
  sim::render::EglPlatform platform{};
  std::unique_ptr<model::Model> policy;
  std::unique_ptr<policy::StepPolicy> rules;
};

// the trajectories: the --task names, --generated tasks of --split, or ALFRED's split
absl::StatusOr<std::unique_ptr<sim::TrajectorySource>> OpenSource(const DatagenFlags& f) {
  if (!f.tasks.empty()) {
    absl::StatusOr<std::vector<rpc::TaskName>> tasks = ParseTaskNames(f.tasks);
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

// --policy and --policy-preset: the model that drives DAgger rollouts
absl::Status LoadPolicy(const DatagenFlags& f, DatagenInputs* in) {
  auto loaded = model::Model::Load(f.policy);
  if (!loaded.ok()) return absl::InvalidArgumentError(absl::StrCat("--policy: ", loaded.status().message()));
  in->policy = std::move(*loaded);
  if (in->policy->config().visual_feature_dim != sim::render::kVisualFeatureDim) {
    return absl::InvalidArgumentError(
        absl::StrCat("--policy ", f.policy, ": visual_feature_dim ", in->policy->config().visual_feature_dim,
                     ", the perception gives ", sim::render::kVisualFeatureDim));
  }
  model::SetModelThreads(1);  // each job steps the model on its own thread
  absl::StatusOr<policy::PolicyOptions> options = policy::Preset(f.policy_preset);
  absl::StatusOr<std::unique_ptr<policy::StepPolicy>> made =
      options.ok() ? policy::StepPolicy::Create(in->policy->config(), *options)
                   : absl::StatusOr<std::unique_ptr<policy::StepPolicy>>(options.status());
  if (!made.ok())
    return absl::InvalidArgumentError(absl::StrCat("--policy-preset: ", made.status().message()));
  in->rules = std::move(*made);
  return absl::OkStatus();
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
  if (f.policy.empty()) return absl::OkStatus();
  return LoadPolicy(f, in);
}

// --out: the folder, and the finished shards of an earlier run into *manifest
absl::Status OpenOutput(const DatagenFlags& f, const fs::path& dir, Manifest* manifest) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--out ", f.out, ": cannot create the folder: ", ec.message()));
  }
  if (fs::exists(dir / "manifest.json")) {
    if (absl::Status s = manifest->Resume(dir / "manifest.json"); !s.ok()) {
      return absl::Status(s.code(), absl::StrCat("--out: ", s.message()));
    }
  }
  return absl::OkStatus();
}

// the shards not yet in the folder into run->pending; returns their trajectories
long QueuePending(const DatagenFlags& f, const Manifest& manifest, int selected, int shards, Run* run) {
  long todo = 0;
  for (int k = 0; k < shards; ++k) {
    if (manifest.Done(k, run->dir)) continue;
    run->pending.push_back(k);
    todo += std::min(f.shard_size, selected - k * f.shard_size);
  }
  return todo;
}

// renders the pending shards on `jobs` threads; returns the seconds taken
double RenderPending(Run& run, sim::render::EglPlatform platform, int jobs) {
  sim::render::RendererOptions options;
  options.platform = platform;
  run.start = std::chrono::steady_clock::now();
  std::vector<std::thread> threads;
  threads.reserve(static_cast<size_t>(jobs));
  for (int j = 0; j < jobs; ++j) threads.emplace_back([&run, &options] { Worker(run, options); });
  for (std::thread& t : threads) t.join();
  return run.Elapsed();
}

// the run's one summary line on stdout
void PrintSummary(const DatagenFlags& f, const Run& run, int skipped, double seconds, int jobs)
    ABSL_EXCLUSIVE_LOCKS_REQUIRED(run.mu) {
  std::printf(
      "datagen: %s %s -> %s: %d shards written, %d already there; %ld trajectories (%ld kept, %ld dropped), "
      "%ld steps, %ld detections, %.1f MB in %.1f s: %.2f trajectories/s, %.1f steps/s, %.0f bytes/step, %d "
      "jobs\n",
      f.generated > 0 ? "generated" : "alfred", f.split.c_str(), f.out.c_str(), run.shards_done, skipped,
      run.trajectories, run.kept, run.dropped, run.steps, run.detections,
      static_cast<double>(run.bytes) / 1e6, seconds,
      seconds > 0 ? static_cast<double>(run.trajectories) / seconds : 0.0,
      seconds > 0 ? static_cast<double>(run.steps) / seconds : 0.0,
      run.steps > 0 ? static_cast<double>(run.bytes) / static_cast<double>(run.steps) : 0.0, jobs);
}

int RunDatagen(const DatagenFlags& f) {
  DatagenInputs in;
  absl::Status opened = Validate(f);
  if (opened.ok()) opened = OpenInputs(f, &in);
  if (!opened.ok()) {
    std::fprintf(stderr, "datagen: %s\n", std::string(opened.message()).c_str());
    return 2;
  }
  Run run;
  run.flags = &f;
  run.policy = in.policy.get();
  run.rules = in.rules.get();
  run.source = in.source.get();
  run.dir = f.out;
  for (int i = 0; i < in.source->size(); i += f.stride) {
    if (f.limit > 0 && static_cast<int>(run.selection.size()) >= f.limit) break;
    run.selection.push_back(i);
  }
  const int selected = static_cast<int>(run.selection.size());
  const int shards = (selected + f.shard_size - 1) / f.shard_size;
  Manifest manifest(f, selected);
  if (absl::Status s = OpenOutput(f, run.dir, &manifest); !s.ok()) {
    std::fprintf(stderr, "datagen: %s\n", std::string(s.message()).c_str());
    return 2;
  }
  const long todo = QueuePending(f, manifest, selected, shards, &run);
  const int skipped = shards - static_cast<int>(run.pending.size());
  if (run.pending.empty()) {
    if (absl::Status s = WriteAtomically(run.dir / "manifest.json", manifest.Text()); !s.ok()) {
      std::fprintf(stderr, "datagen: %s\n", std::string(s.message()).c_str());
      return 1;
    }
    std::printf("datagen: all %d shards of %d trajectories are already in %s; nothing written\n", shards,
                selected, f.out.c_str());
    return 0;
  }
  {
    absl::MutexLock l(&run.mu);
    run.manifest = &manifest;
    run.todo = todo;
  }
  const int jobs = std::min<int>(f.jobs, static_cast<int>(run.pending.size()));
  const double seconds = RenderPending(run, in.platform, jobs);
  absl::MutexLock l(&run.mu);
  if (!f.quiet) std::fputc('\n', stderr);
  if (!run.error.ok()) {
    std::fprintf(stderr, "datagen: %s (finished shards are kept; rerun to resume)\n",
                 std::string(run.error.message()).c_str());
    return 1;
  }
  PrintSummary(f, run, skipped, seconds, jobs);
  return 0;
}
#endif  // EMBERT_WITH_RENDERING

}  // namespace

void AddDatagenCommand(CLI::App& app, int* exit_code) {
  auto f = std::make_shared<DatagenFlags>();
  CLI::App* cmd =
      app.add_subcommand("datagen", "Render expert trajectories into training shards (embert-datagen-1)");
  cmd->add_option("--split", f->split, "train or valid_seen (valid_unseen with --generated)")->required();
  cmd->add_option("--alfred", f->alfred, "ALFRED root (default: $EMBERT_ALFRED_DIR or data/alfred)");
  cmd->add_option("--generated", f->generated, "render N procedural tasks of --split instead of ALFRED's");
  cmd->add_option("--task", f->tasks,
                  "render this task instead of the split's (repeatable; --split still names the data set): "
                  "<split>/<task>/<trial> under --alfred, the path of a trial folder or its traj_data.json, or "
                  "generated/<split>/<seed>[/<task_type>]")
      ->excludes("--generated");
  cmd->add_option("--seed", f->seed, "generation seed of --generated; with --policy, of the coin flips")
      ->capture_default_str();
  cmd->add_option("--out", f->out, "output folder (manifest.json, shard-KKKKK.safetensors)")->required();
  cmd->add_option("--jobs", f->jobs, "render threads, each with its own renderer [1, 64]")
      ->capture_default_str();
  cmd->add_option("--limit", f->limit, "keep the first N trajectories after striding (0 = all)")
      ->capture_default_str();
  cmd->add_option("--stride", f->stride, "take every K-th trajectory of the split")->capture_default_str();
  cmd->add_option("--shard-size", f->shard_size, "trajectories per shard")->capture_default_str();
  cmd->add_option("--egl", f->egl, "EGL platform: auto, surfaceless or device")->capture_default_str();
  cmd->add_flag("--quiet", f->quiet, "no progress line on stderr");
  cmd->add_option(
      "--policy", f->policy,
      "model folder: DAgger rollouts (the model drives, the corrective expert labels every state)");
  cmd->add_option("--beta", f->beta, "with --policy: probability that a step carries out the expert's label")
      ->capture_default_str();
  cmd->add_option("--policy-preset", f->policy_preset,
                  "with --policy: the rules over the model's choices, as embertd's sessions have them "
                  "(embert, guided, network)")
      ->capture_default_str();
  cmd->callback([f, exit_code] { *exit_code = RunDatagen(*f); });
}

}  // namespace embert::sim_worker
