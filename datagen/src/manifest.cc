#include "embert/datagen/manifest.h"

#include <fstream>
#include <utility>

#include "absl/strings/str_cat.h"
#include "embert/datagen/shard.h"
#include "embert/sim/action.h"
#include "embert/sim/alfred.h"
#include "embert/sim/object_class.h"

namespace embert::datagen {

namespace fs = std::filesystem;
using nlohmann::json;

Manifest::Manifest(const ManifestParams& p) {
  j_ = {{"format", kDatagenFormat},
        {"split", p.split},
        {"source", !p.tasks.empty()     ? "tasks"
                   : p.generated_source ? "generated"
                                        : "alfred"},
        {"feature_dim", kFeatureDim},
        {"image_width", 300},
        {"image_height", 300},
        {"view_yaw_offsets_deg", {0, 90, 180, 270}},
        {"max_detections_per_view", {36, 18, 18, 18}},
        {"shard_size", p.shard_size},
        {"total_trajectories_selected", p.selected},
        {"selection",
         {{"stride", p.stride},
          {"limit", p.limit},
          {"generated", p.generated},
          {"seed", p.generated_source ? p.seed : 0}}}};
  // only when set, so that manifests written before the key resume as they were
  if (p.leaves_out_dev) j_["selection"]["left_out"] = sim::kDevSplit;
  json actions = json::array();
  for (int a = 0; a < sim::kNumActionTypes; ++a)
    actions.push_back(sim::ActionName(static_cast<sim::ActionType>(a)));
  j_["actions"] = actions;
  json classes = json::array();
  for (int c = 0; c < sim::kNumObjectClasses; ++c)
    classes.push_back(sim::ClassName(static_cast<sim::ObjectClass>(c)));
  j_["classes"] = classes;
  if (!p.tasks.empty()) j_["tasks"] = p.tasks;
  if (!p.policy.is_null()) j_["policy"] = p.policy;
}

absl::Status Manifest::Resume(const fs::path& path) {
  std::ifstream in(path);
  json old = json::parse(in, nullptr, false);
  if (old.is_discarded() || !old.is_object()) {
    return absl::FailedPreconditionError(
        absl::StrCat(path.string(), " is not a JSON object; delete it or use another --out"));
  }
  for (const char* key : {"format", "split", "source", "tasks", "shard_size", "total_trajectories_selected",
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

bool Manifest::Done(int k, const fs::path& dir) const {
  return shards_.count(k) != 0 && fs::is_regular_file(dir / ShardFile(k));
}

void Manifest::Finish(int k, json entry, std::vector<json> dropped) {
  shards_[k] = std::move(entry);
  dropped_[k] = std::move(dropped);
}

std::string Manifest::Text() const {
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

}  // namespace embert::datagen
