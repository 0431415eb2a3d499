#include "named_task.h"

#include <filesystem>
#include <optional>

#include "absl/strings/str_cat.h"
#include "embert/rpc/quoted_value.h"
#include "embert/sim/alfred.h"
#include "embert/sim/procgen/generate.h"
#include "embert/sim/procgen/traj_json.h"
#include "embert/sim/task.h"

namespace embert::sim_worker {
namespace {

namespace fs = std::filesystem;

// the ALFRED root is the folder that holds json_2.1.0/
std::string RootOf(const fs::path& trial_dir) {
  for (fs::path p = trial_dir; !p.empty() && p != p.root_path(); p = p.parent_path()) {
    if (p.filename() == "json_2.1.0") return p.parent_path().string();
  }
  return "";
}

absl::StatusOr<sim::ReplayEpisode> LoadGenerated(const rpc::TaskName& task) {
  absl::StatusOr<sim::procgen::Split> split = sim::procgen::SplitFromName(task.split);
  if (!split.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("--task ", task.ref, ": split ",
                                                   rpc::QuotedValue(task.split),
                                                   " is not train, valid_seen or valid_unseen"));
  }
  std::optional<sim::TaskType> type;
  if (!task.task_type.empty()) {
    absl::StatusOr<sim::TaskType> t = sim::TaskTypeFromName(task.task_type);
    if (!t.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("--task ", task.ref, ": task type ",
                                                     rpc::QuotedValue(task.task_type),
                                                     " is not an ALFRED task type"));
    }
    type = *t;
  }
  absl::StatusOr<sim::procgen::GeneratedTask> generated =
      sim::procgen::GenerateTaskFromSpec(*split, task.seed, type ? &*type : nullptr);
  if (!generated.ok()) return generated.status();
  sim::ReplayEpisode episode = sim::procgen::ToReplayEpisode(*generated);
  episode.name = absl::StrCat(task.ref, " (", generated->Name(), ")");
  return episode;
}

absl::StatusOr<sim::ReplayEpisode> LoadAlfred(const rpc::TaskName& task, const std::string& alfred_root) {
  if (task.trial_dir.empty()) {
    if (absl::Status d = sim::RefuseDevRef("--task", task.ref); !d.ok()) return d;
  }
  std::string root = alfred_root;
  if (root.empty()) root = task.trial_dir.empty() ? sim::DefaultAlfredRoot() : RootOf(task.trial_dir);
  if (root.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("--task ", task.trial_dir, ": not under a json_2.1.0 folder; pass --alfred"));
  }
  const std::string path = task.TrajDataPath(root);
  absl::StatusOr<std::string> text = sim::ReadTextFile(path);
  if (!text.ok())
    return absl::NotFoundError(absl::StrCat("--task ", task.ref, ": ", text.status().message()));
  absl::StatusOr<sim::AlfredTrajectory> traj = sim::ParseTrajData(*text);
  if (!traj.ok()) return absl::DataLossError(absl::StrCat(path, ": ", traj.status().message()));
  absl::StatusOr<sim::AlfredLayout> layout = sim::ReadAlfredLayout(root, traj->scene_num);
  if (!layout.ok()) return layout.status();
  return sim::BuildAlfredEpisode(*traj, *layout, task.ref);
}

}  // namespace

absl::StatusOr<sim::ReplayEpisode> LoadNamedTask(const rpc::TaskName& task, const std::string& alfred_root) {
  return task.generated ? LoadGenerated(task) : LoadAlfred(task, alfred_root);
}

absl::StatusOr<std::vector<rpc::TaskName>> ParseTaskNames(const std::vector<std::string>& names) {
  std::vector<rpc::TaskName> out;
  for (const std::string& n : names) {
    absl::StatusOr<rpc::TaskName> t = rpc::ParseTaskName("--task", n);
    if (!t.ok()) return t.status();
    out.push_back(*std::move(t));
  }
  return out;
}

}  // namespace embert::sim_worker
