#include "service/task_catalog.h"

#include <algorithm>
#include <filesystem>
#include <optional>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "embert/rpc/quoted_value.h"
#include "embert/sim/procgen/generate.h"
#include "nlohmann/json.hpp"

namespace embert::sim_worker {
namespace {

struct Annotation {
  std::string goal;
  std::vector<std::string> instructions;
};

// turk_annotations.anns[*]: task_desc and high_descs (the importer keeps only the first)
absl::StatusOr<std::vector<Annotation>> ReadAnnotations(const std::string& text, const std::string& path) {
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded()) return absl::InvalidArgumentError(absl::StrCat(path, ": not JSON"));
  std::vector<Annotation> out;
  auto anns = j.find("turk_annotations");
  if (anns == j.end() || !anns->is_object() || !anns->contains("anns") || !(*anns)["anns"].is_array()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": turk_annotations.anns is missing"));
  }
  for (const auto& a : (*anns)["anns"]) {
    Annotation x;
    if (a.contains("task_desc") && a["task_desc"].is_string()) x.goal = a["task_desc"];
    if (a.contains("high_descs") && a["high_descs"].is_array()) {
      for (const auto& d : a["high_descs"]) {
        if (d.is_string()) x.instructions.push_back(d.get<std::string>());
      }
    }
    out.push_back(std::move(x));
  }
  return out;
}

}  // namespace

bool IsFolderName(const std::string& name) {
  if (name.empty() || name.size() > 255 || name == "." || name == "..") return false;
  for (char c : name) {
    if (c < 0x20 || c > 0x7e || c == '/' || c == '\\') return false;
  }
  return true;
}

absl::Status ValidateTaskRef(const std::string& ref, const std::string& field) {
  bool ok = ref.size() <= 3 * 256;
  std::vector<std::string> parts;
  if (ok) parts = absl::StrSplit(ref, '/');
  ok = ok && parts.size() == 3;
  for (const std::string& p : parts) ok = ok && IsFolderName(p);
  if (!ok) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, " = ", rpc::QuotedValue(ref),
                     " is not <split>/<task>/<trial> (three folder names of printable ASCII, no '..')"));
  }
  return absl::OkStatus();
}

TaskCatalog::TaskCatalog(std::string alfred_root) : root_(std::move(alfred_root)) {}

absl::StatusOr<TaskCatalog::Split*> TaskCatalog::GetSplit(const std::string& split) {
  if (!IsFolderName(split)) {
    return absl::InvalidArgumentError(
        absl::StrCat("split = ", rpc::QuotedValue(split), " is not a split folder name"));
  }
  absl::MutexLock l(&mu_);
  auto it = splits_.find(split);
  if (it != splits_.end()) return it->second.get();
  auto source = sim::AlfredSource::Create(root_, split);
  if (!source.ok()) return absl::NotFoundError(std::string(source.status().message()));
  auto s = std::make_unique<Split>();
  s->source = std::move(*source);
  for (int i = 0; i < s->source->size(); ++i) {
    const std::filesystem::path p(s->source->path(i));
    s->index[absl::StrCat(p.parent_path().parent_path().filename().string(), "/",
                          p.parent_path().filename().string())] = i;
  }
  Split* raw = s.get();
  splits_[split] = std::move(s);
  return raw;
}

absl::StatusOr<std::vector<TaskListing>> TaskCatalog::List(const std::string& split,
                                                           const std::string& task_type, uint32_t offset,
                                                           uint32_t limit, int* total) {
  absl::StatusOr<Split*> s = GetSplit(split);
  if (!s.ok()) return s.status();
  Split& sp = **s;
  {
    absl::MutexLock l(&mu_);
    if (sp.listings.empty()) {
      for (const auto& [name, i] : sp.index) {
        const std::string& path = sp.source->path(i);
        auto text = sim::ReadTextFile(path);
        if (!text.ok()) return text.status();
        auto traj = sim::ParseTrajData(*text);
        if (!traj.ok()) {
          return absl::DataLossError(absl::StrCat(path, ": ", traj.status().message()));
        }
        auto anns = ReadAnnotations(*text, path);
        TaskListing t;
        t.ref = absl::StrCat(sp.source->folder(), "/", name);
        t.task_type = traj->task_type;
        t.scene = absl::StrCat("FloorPlan", traj->scene_num);
        t.num_annotations = anns.ok() ? static_cast<int>(anns->size()) : 1;
        t.expert_steps = static_cast<int>(traj->low_actions.size());
        t.goal = traj->goal;
        sp.listings.push_back(std::move(t));
      }
    }
  }
  std::vector<TaskListing> matching;
  for (const TaskListing& t : sp.listings) {
    if (task_type.empty() || t.task_type == task_type) matching.push_back(t);
  }
  *total = static_cast<int>(matching.size());
  // unsigned throughout: an offset past the end is an empty page, never a negative index
  const size_t begin = std::min<size_t>(offset, matching.size());
  const size_t end = limit > 0 ? std::min<size_t>(matching.size(), begin + limit) : matching.size();
  return std::vector<TaskListing>(matching.begin() + static_cast<std::ptrdiff_t>(begin),
                                  matching.begin() + static_cast<std::ptrdiff_t>(end));
}

absl::StatusOr<sim::ReplayEpisode> TaskCatalog::Load(const std::string& ref, uint32_t annotation) {
  if (absl::Status v = ValidateTaskRef(ref, "task.alfred"); !v.ok()) return v;
  if (absl::Status d = sim::RefuseDevRef("task.alfred", ref); !d.ok()) return d;
  const size_t slash = ref.find('/');
  absl::StatusOr<Split*> s = GetSplit(ref.substr(0, slash));
  if (!s.ok()) return s.status();
  auto it = (*s)->index.find(ref.substr(slash + 1));
  if (it == (*s)->index.end()) {
    return absl::NotFoundError(absl::StrCat("task.alfred = ", rpc::QuotedValue(ref),
                                            " names no trajectory under ", root_, "/json_2.1.0"));
  }
  auto episode = (*s)->source->Load(it->second);
  if (!episode.ok()) return episode.status();
  auto text = sim::ReadTextFile((*s)->source->path(it->second));
  if (!text.ok()) return text.status();
  auto anns = ReadAnnotations(*text, (*s)->source->path(it->second));
  if (!anns.ok()) return anns.status();
  if (annotation >= anns->size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("annotation = ", annotation, " is outside [0, ", anns->size(), ") for ", ref));
  }
  const Annotation& a = (*anns)[annotation];
  if (!a.goal.empty()) episode->goal = a.goal;
  if (!a.instructions.empty()) episode->instructions = a.instructions;
  return episode;
}

absl::StatusOr<sim::ReplayEpisode> TaskCatalog::LoadGenerated(const std::string& split, uint64_t seed,
                                                              const std::string& task_type,
                                                              uint32_t annotation) {
  auto s = sim::procgen::SplitFromName(split);
  if (!s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("task.generated.split = ", rpc::QuotedValue(split),
                                                   " is not train, valid_seen or valid_unseen"));
  }
  std::optional<sim::TaskType> type;
  if (!task_type.empty()) {
    auto t = sim::TaskTypeFromName(task_type);
    if (!t.ok()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "task.generated.task_type = ", rpc::QuotedValue(task_type), " is not an ALFRED task type"));
    }
    type = *t;
  }
  auto task = sim::procgen::GenerateTaskFromSpec(*s, seed, type ? &*type : nullptr);
  if (!task.ok()) return task.status();
  if (annotation >= task->annotations.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("annotation = ", annotation, " is outside [0, ", task->annotations.size(), ")"));
  }
  sim::ReplayEpisode episode = sim::procgen::ToReplayEpisode(*task);
  const auto& a = task->annotations[annotation];
  episode.goal = a.task_desc;
  episode.instructions = a.high_descs;
  return episode;
}

absl::StatusOr<std::vector<TaskListing>> TaskCatalog::ListGenerated(const std::string& split,
                                                                    uint64_t first_seed, uint32_t count) {
  auto s = sim::procgen::SplitFromName(split);
  if (!s.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("split = ", rpc::QuotedValue("generated/" + split),
                     " is not generated/train, generated/valid_seen or generated/valid_unseen"));
  }
  std::vector<TaskListing> out;
  for (uint32_t k = 0; k < count; ++k) {
    const uint64_t seed = first_seed + k;
    auto task = sim::procgen::GenerateTaskFromSpec(*s, seed, nullptr);
    if (!task.ok()) return task.status();
    TaskListing t;
    t.generated_split = split;
    t.generated_seed = seed;
    t.task_type = sim::TaskTypeName(task->task.type);
    t.scene = task->scene.name;
    t.num_annotations = static_cast<int>(task->annotations.size());
    t.expert_steps = static_cast<int>(sim::procgen::ToReplayEpisode(*task).expert.size());
    if (!task->annotations.empty()) t.goal = task->annotations[0].task_desc;
    out.push_back(std::move(t));
  }
  return out;
}

}  // namespace embert::sim_worker
