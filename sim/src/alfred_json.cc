// traj_data.json, layout files and ALFRED object ids.
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "embert/sim/alfred.h"
#include "embert/sim/npy.h"

namespace embert::sim {
namespace {

using nlohmann::json;

constexpr size_t kMaxListSize = 100000;
constexpr size_t kMaxFileBytes = size_t{64} << 20;

const json& Field(const json& j, const char* key, const std::string& where) {
  if (!j.is_object() || !j.contains(key)) {
    throw std::invalid_argument(absl::StrCat(where, ".", key, " is missing"));
  }
  return j.at(key);
}

std::string Str(const json& j, const char* key, const std::string& where) {
  const json& v = Field(j, key, where);
  if (!v.is_string()) throw std::invalid_argument(absl::StrCat(where, ".", key, " is not a string"));
  return v.get<std::string>();
}

double Num(const json& j, const char* key, const std::string& where) {
  const json& v = Field(j, key, where);
  if (!v.is_number()) throw std::invalid_argument(absl::StrCat(where, ".", key, " is not a number"));
  const double d = v.get<double>();
  if (!std::isfinite(d) || std::abs(d) > 1e6) {
    throw std::invalid_argument(absl::StrCat(where, ".", key, " = ", d, " is out of range"));
  }
  return d;
}

const json& List(const json& j, const char* key, const std::string& where) {
  const json& v = Field(j, key, where);
  if (!v.is_array()) throw std::invalid_argument(absl::StrCat(where, ".", key, " is not a list"));
  if (v.size() > kMaxListSize) {
    throw std::invalid_argument(
        absl::StrCat(where, ".", key, " has ", v.size(), " entries, more than ", kMaxListSize));
  }
  return v;
}

std::string OptStr(const json& j, const char* key) {
  if (!j.is_object()) return "";
  auto it = j.find(key);
  return it != j.end() && it->is_string() ? it->get<std::string>() : "";
}

// task_id, task_type and pddl_params
void ParseTask(const json& d, AlfredTrajectory* t) {
  t->task_id = OptStr(d, "task_id");
  t->task_type = Str(d, "task_type", "traj");
  const json& p = Field(d, "pddl_params", "traj");
  t->object_target = Str(p, "object_target", "pddl_params");
  t->parent_target = OptStr(p, "parent_target");
  t->toggle_target = OptStr(p, "toggle_target");
  t->mrecep_target = OptStr(p, "mrecep_target");
  const json& sliced = Field(p, "object_sliced", "pddl_params");
  if (!sliced.is_boolean()) throw std::invalid_argument("pddl_params.object_sliced is not a bool");
  t->object_sliced = sliced.get<bool>();
}

// scene: the floor plan, the agent's start, object poses and switches
void ParseScene(const json& d, AlfredTrajectory* t) {
  const json& s = Field(d, "scene", "traj");
  const json& sn = Field(s, "scene_num", "scene");
  if (!sn.is_number_integer() || sn.get<int64_t>() < 0 || sn.get<int64_t>() > 100000) {
    throw std::invalid_argument("scene.scene_num is not a scene number");
  }
  t->scene_num = sn.get<int>();
  const json& ia = Field(s, "init_action", "scene");
  t->init_x = Num(ia, "x", "init_action");
  t->init_y = Num(ia, "y", "init_action");
  t->init_z = Num(ia, "z", "init_action");
  t->init_rotation = Num(ia, "rotation", "init_action");
  t->init_horizon = Num(ia, "horizon", "init_action");
  const json& poses = List(s, "object_poses", "scene");
  for (size_t i = 0; i < poses.size(); ++i) {
    const std::string w = absl::StrCat("object_poses[", i, "]");
    AlfredTrajectory::Pose pose;
    pose.object_name = Str(poses[i], "objectName", w);
    const json& pos = Field(poses[i], "position", w);
    pose.position = {Num(pos, "x", w + ".position"), Num(pos, "y", w + ".position"),
                     Num(pos, "z", w + ".position")};
    if (poses[i].contains("rotation")) pose.yaw = Num(poses[i].at("rotation"), "y", w + ".rotation");
    t->object_poses.push_back(std::move(pose));
  }
  if (s.contains("object_toggles")) {
    const json& toggles = List(s, "object_toggles", "scene");
    for (size_t i = 0; i < toggles.size(); ++i) {
      const std::string w = absl::StrCat("object_toggles[", i, "]");
      const json& on = Field(toggles[i], "isOn", w);
      if (!on.is_boolean()) throw std::invalid_argument(w + ".isOn is not a bool");
      t->object_toggles.push_back({Str(toggles[i], "objectType", w), on.get<bool>()});
    }
  }
  if (s.contains("dirty_and_empty") && s.at("dirty_and_empty").is_boolean()) {
    t->dirty_and_empty = s.at("dirty_and_empty").get<bool>();
  }
}

// plan.low_actions: the expert's actions with their target ids
void ParseLowActions(const json& d, AlfredTrajectory* t) {
  const json& plan = Field(d, "plan", "traj");
  const json& low = List(plan, "low_actions", "plan");
  for (size_t i = 0; i < low.size(); ++i) {
    const std::string w = absl::StrCat("low_actions[", i, "]");
    const json& api = Field(low[i], "api_action", w);
    AlfredTrajectory::LowAction a;
    a.action = Str(api, "action", w + ".api_action");
    a.object_id = OptStr(api, "objectId");
    a.receptacle_id = OptStr(api, "receptacleObjectId");
    const json& hi = Field(low[i], "high_idx", w);
    if (!hi.is_number_integer() || hi.get<int64_t>() < 0 || hi.get<int64_t>() > 10000) {
      throw std::invalid_argument(w + ".high_idx is not a small integer");
    }
    a.high_idx = hi.get<int>();
    t->low_actions.push_back(std::move(a));
  }
}

// turk_annotations (optional): the language; the first is the goal and instructions
void ParseAnnotations(const json& d, AlfredTrajectory* t) {
  if (!d.contains("turk_annotations")) return;
  const json& anns = List(d.at("turk_annotations"), "anns", "turk_annotations");
  for (const json& ann : anns) {
    Annotation a;
    a.goal = OptStr(ann, "task_desc");
    if (ann.contains("high_descs") && ann.at("high_descs").is_array()) {
      for (const json& h : ann.at("high_descs")) {
        if (h.is_string()) a.instructions.push_back(h.get<std::string>());
      }
    }
    t->annotations.push_back(std::move(a));
  }
  if (!t->annotations.empty()) {
    t->goal = t->annotations[0].goal;
    t->instructions = t->annotations[0].instructions;
  }
}

void ParseInto(const json& d, AlfredTrajectory* t) {
  ParseTask(d, t);
  ParseScene(d, t);
  ParseLowActions(d, t);
  ParseAnnotations(d, t);
}

}  // namespace

absl::StatusOr<AlfredTrajectory> ParseTrajData(absl::string_view text) {
  if (text.size() > kMaxFileBytes) {
    return absl::InvalidArgumentError(
        absl::StrCat("traj_data: ", text.size(), " bytes is more than ", kMaxFileBytes));
  }
  json d = json::parse(text.begin(), text.end(), nullptr, /*allow_exceptions=*/false);
  if (d.is_discarded()) return absl::InvalidArgumentError("traj_data: not valid JSON");
  AlfredTrajectory t;
  try {
    ParseInto(d, &t);
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("traj_data: ", e.what()));
  }
  return t;
}

std::string DefaultAlfredRoot() {
  const char* env = std::getenv("EMBERT_ALFRED_DIR");
  if (env != nullptr && env[0] != '\0') return env;
#ifdef EMBERT_DEFAULT_ALFRED_DIR
  return EMBERT_DEFAULT_ALFRED_DIR;
#else
  return "data/alfred";
#endif
}

absl::StatusOr<std::string> ReadTextFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open ", path));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return absl::DataLossError(absl::StrCat("error reading ", path));
  return ss.str();
}

absl::StatusOr<AlfredId> ParseAlfredId(absl::string_view id) {
  std::vector<std::string> parts = absl::StrSplit(id, '|');
  if (parts.size() != 4 && parts.size() != 5) {
    return absl::InvalidArgumentError(
        absl::StrCat("object id \"", std::string(id.data(), id.size()), "\" is not Type|x|y|z[|Part]"));
  }
  AlfredId out;
  double v[3];
  for (int i = 0; i < 3; ++i) {
    if (!absl::SimpleAtod(parts[1 + i], &v[i]) || !std::isfinite(v[i])) {
      return absl::InvalidArgumentError(absl::StrCat("object id \"", std::string(id.data(), id.size()),
                                                     "\": coordinate \"", parts[1 + i],
                                                     "\" is not a number"));
    }
  }
  out.position = {v[0], v[1], v[2]};
  out.base = absl::StrCat(parts[0], "|", parts[1], "|", parts[2], "|", parts[3]);
  out.type = parts[0];
  if (parts.size() == 5) {
    out.part = parts[4];
    out.type = parts[4].substr(0, parts[4].find('_'));
  }
  return out;
}

absl::StatusOr<AlfredLayout> ReadAlfredLayout(const std::string& root, int scene_num) {
  const std::string base = absl::StrCat(root, "/layouts/FloorPlan", scene_num);
  AlfredLayout layout;
  auto npy = ReadNpyFile(base + "-layout.npy");
  if (!npy.ok()) return npy.status();
  if (npy->shape.size() != 2 || npy->shape[1] != 2) {
    return absl::InvalidArgumentError(absl::StrCat(base, "-layout.npy: shape must be [K, 2]"));
  }
  for (int64_t i = 0; i < npy->shape[0]; ++i) {
    const double x = npy->values[2 * i], z = npy->values[2 * i + 1];
    if (!std::isfinite(x) || !std::isfinite(z) || std::abs(x) > 1e4 || std::abs(z) > 1e4) {
      return absl::InvalidArgumentError(absl::StrCat(base, "-layout.npy: row ", i, " is out of range"));
    }
    layout.reachable.push_back(
        {static_cast<int>(std::lround(x / kGridSize)), static_cast<int>(std::lround(z / kGridSize))});
  }
  auto text = ReadTextFile(base + "-openable.json");
  if (!text.ok()) return text.status();
  json j = json::parse(*text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    return absl::InvalidArgumentError(absl::StrCat(base, "-openable.json: not a JSON object"));
  }
  for (auto it = j.begin(); it != j.end(); ++it) {
    const json& v = it.value();
    if (!v.is_array() || v.size() != 4 || !v[0].is_number() || !v[1].is_number() || !v[2].is_number() ||
        !v[3].is_number()) {
      return absl::InvalidArgumentError(
          absl::StrCat(base, "-openable.json: \"", it.key(), "\" must map to [x, z, rotation, horizon]"));
    }
    layout.receptacles.push_back(
        {it.key(), v[0].get<double>(), v[1].get<double>(), v[2].get<double>(), v[3].get<double>()});
  }
  std::sort(layout.receptacles.begin(), layout.receptacles.end(),
            [](const auto& a, const auto& b) { return a.id < b.id; });
  return layout;
}

absl::StatusOr<std::unique_ptr<AlfredSource>> AlfredSource::Create(const std::string& root,
                                                                   const std::string& split) {
  namespace fs = std::filesystem;
  const std::string folder = split == kDevSplit ? kDevFolder : split;
  const fs::path dir = fs::path(root) / "json_2.1.0" / folder;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    return absl::NotFoundError(
        absl::StrCat("ALFRED split folder ", dir.string(), " does not exist (is the dataset unpacked?)"));
  }
  std::unique_ptr<AlfredSource> s(new AlfredSource());
  s->root_ = root;
  s->split_ = split;
  s->folder_ = folder;
  for (const auto& task : fs::directory_iterator(dir, ec)) {
    if (!task.is_directory()) continue;
    for (const auto& trial : fs::directory_iterator(task.path(), ec)) {
      const fs::path f = trial.path() / "traj_data.json";
      if (fs::is_regular_file(f, ec)) s->paths_.push_back(f.string());
    }
  }
  std::sort(s->paths_.begin(), s->paths_.end());
  if (split == kDevSplit) {
    std::vector<std::string> train = std::move(s->paths_);
    s->paths_.clear();
    for (size_t i = 0; i < train.size(); ++i) {
      if (InDevSplit(static_cast<int>(i))) s->paths_.push_back(std::move(train[i]));
    }
  }
  if (s->paths_.empty()) {
    return absl::NotFoundError(absl::StrCat("no traj_data.json under ", dir.string()));
  }
  return s;
}

absl::Status RefuseDevRef(absl::string_view field, const std::string& ref) {
  if (ref.substr(0, ref.find('/')) != kDevSplit) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat(field, " = \"", ref, "\": ", kDevSplit, " is a cut of ",
                                                 kDevFolder, ", not a folder; its tasks are ", kDevFolder,
                                                 "/<task>/<trial>"));
}

absl::StatusOr<ReplayEpisode> AlfredSource::Load(int i) const {
  if (i < 0 || i >= size()) {
    return absl::OutOfRangeError(absl::StrCat("episode ", i, " is not in [0, ", size(), ")"));
  }
  const std::string& path = paths_[static_cast<size_t>(i)];
  auto text = ReadTextFile(path);
  if (!text.ok()) return text.status();
  auto traj = ParseTrajData(*text);
  if (!traj.ok()) return absl::InvalidArgumentError(absl::StrCat(path, ": ", traj.status().message()));
  const AlfredLayout* layout = nullptr;
  {
    absl::MutexLock lock(&mu_);
    auto it = layouts_.find(traj->scene_num);
    if (it == layouts_.end()) {
      auto l = ReadAlfredLayout(root_, traj->scene_num);
      if (!l.ok()) return l.status();
      it = layouts_.emplace(traj->scene_num, std::move(*l)).first;
    }
    layout = &it->second;  // std::map nodes are stable and never erased
  }
  // the name is <task>/<trial>, as in splits.json
  const std::filesystem::path p(path);
  const std::string name = absl::StrCat(p.parent_path().parent_path().filename().string(), "/",
                                        p.parent_path().filename().string());
  auto episode = BuildAlfredEpisode(*traj, *layout, name);
  if (episode.ok()) episode->annotations = std::move(traj->annotations);
  return episode;
}

}  // namespace embert::sim
