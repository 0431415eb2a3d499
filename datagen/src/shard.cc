#include "embert/datagen/shard.h"

#include <unistd.h>

#include <cstring>
#include <fstream>
#include <string_view>
#include <system_error>

#include <nlohmann/json.hpp>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "embert/model/safetensors.h"

namespace embert::datagen {
namespace {

using model::DType;

template <typename T>
std::string Bytes(const std::vector<T>& v) {
  std::string s(v.size() * sizeof(T), '\0');
  if (!v.empty()) std::memcpy(s.data(), v.data(), s.size());
  return s;
}

template <typename T>
void Append(std::vector<T>* to, const std::vector<T>& from) {
  to->insert(to->end(), from.begin(), from.end());
}

}  // namespace

int SceneNumber(const std::string& scene_name) {
  int n = -1;
  constexpr std::string_view kPrefix = "FloorPlan";
  if (scene_name.rfind(kPrefix, 0) == 0 && absl::SimpleAtoi(scene_name.substr(kPrefix.size()), &n)) {
    return n;
  }
  return -1;
}

void SetInstructionEnds(TrajectoryRecord* t) {
  const size_t steps = t->instr.size();
  t->instr_end.assign(steps, 0);
  for (size_t i = 0; i + 1 < steps; ++i) t->instr_end[i] = t->instr[i + 1] > t->instr[i];
}

void ShardBuilder::Add(const TrajectoryRecord& t) {
  int32_t at = step_dets_.back();
  for (int s = 0; s < t.steps(); ++s) {
    const size_t first = static_cast<size_t>(kViews) * static_cast<size_t>(s);
    for (size_t v = 0; v < static_cast<size_t>(kViews); ++v) at += t.view_counts[first + v];
    step_dets_.push_back(at);
  }
  traj_steps_.push_back(traj_steps_.back() + t.steps());
  Append(&view_counts_, t.view_counts);
  Append(&action_, t.action);
  Append(&executed_, t.executed);
  Append(&instr_end_, t.instr_end);
  Append(&object_, t.object);
  Append(&nav_object_, t.nav_object);
  Append(&receptacle_, t.receptacle);
  Append(&instr_, t.instr);
  Append(&yaw_deg_, t.yaw_deg);
  Append(&horizon_deg_, t.horizon_deg);
  Append(&features_, t.features);
  Append(&box_, t.box);
  Append(&area_, t.area);
  Append(&cls_, t.cls);
  nlohmann::json anns = nlohmann::json::array();
  for (const sim::Annotation& a : t.annotations) {
    anns.push_back({{"goal", a.goal}, {"instructions", a.instructions}});
  }
  nlohmann::json j = {
      {"name", t.name}, {"task_type", t.task_type}, {"scene", t.scene}, {"annotations", anns}};
  meta_.push_back(j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
}

std::string ShardBuilder::Serialize() const {
  const int64_t n = trajectories(), steps = this->steps(), dets = detections();
  model::SafetensorsWriter w;
  w.AddRaw("traj_steps", DType::kI32, {n + 1}, Bytes(traj_steps_));
  w.AddRaw("step_dets", DType::kI32, {steps + 1}, Bytes(step_dets_));
  w.AddRaw("step_view_counts", DType::kU8, {steps, kViews}, Bytes(view_counts_));
  w.AddRaw("step_action", DType::kU8, {steps}, Bytes(action_));
  w.AddRaw("step_executed_action", DType::kU8, {steps}, Bytes(executed_));
  w.AddRaw("step_object", DType::kI16, {steps}, Bytes(object_));
  w.AddRaw("step_nav_object", DType::kI16, {steps}, Bytes(nav_object_));
  w.AddRaw("step_receptacle", DType::kI16, {steps}, Bytes(receptacle_));
  w.AddRaw("step_instr", DType::kI16, {steps}, Bytes(instr_));
  w.AddRaw("step_instr_end", DType::kU8, {steps}, Bytes(instr_end_));
  w.AddRaw("step_agent_yaw_deg", DType::kF32, {steps}, Bytes(yaw_deg_));
  w.AddRaw("step_horizon_deg", DType::kF32, {steps}, Bytes(horizon_deg_));
  w.AddRaw("det_features", DType::kF16, {dets, kFeatureDim}, Bytes(features_));
  w.AddRaw("det_box", DType::kI16, {dets, 4}, Bytes(box_));
  w.AddRaw("det_area", DType::kI32, {dets}, Bytes(area_));
  w.AddRaw("det_class", DType::kU8, {dets}, Bytes(cls_));
  std::string trajectories = "[";
  for (size_t i = 0; i < meta_.size(); ++i) absl::StrAppend(&trajectories, i ? "," : "", meta_[i]);
  trajectories += "]";
  w.SetMetadata("format", kDatagenFormat);
  w.SetMetadata("trajectories", trajectories);
  return w.Serialize();
}

std::string ShardFile(int k) { return absl::StrFormat("shard-%05d.safetensors", k); }

absl::Status WriteAtomically(const std::filesystem::path& path, const std::string& bytes) {
  const std::filesystem::path tmp = absl::StrCat(path.string(), ".tmp.", getpid());
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) return absl::InternalError(absl::StrCat("cannot write ", tmp.string()));
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!f) return absl::InternalError(absl::StrCat("short write to ", tmp.string()));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return absl::InternalError(absl::StrCat("cannot rename ", tmp.string(), ": ", ec.message()));
  return absl::OkStatus();
}

}  // namespace embert::datagen
