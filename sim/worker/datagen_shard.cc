// (built only with EMBERT_WITH_RENDERING: it renders)
#ifdef EMBERT_WITH_RENDERING
#include "datagen_shard.h"

#include <cstring>
#include <string_view>

#include <nlohmann/json.hpp>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "embert/model/safetensors.h"
#include "embert/sim/episode.h"
#include "embert/sim/render/world_scene.h"
#include "embert/sim/task.h"

namespace embert::sim_worker {
namespace {

namespace render = embert::sim::render;
using model::DType;

// the row of `handle` relative to the step's first detection: in the front
// view only, or in any view; -1 if not detected
int16_t RowOf(const render::Panorama& pano, sim::ObjectHandle handle, bool front_only) {
  if (handle == sim::kNoObject) return -1;
  int base = 0;
  for (int v = 0; v < (front_only ? 1 : render::kPanoramaViews); ++v) {
    const std::vector<render::Detection>& dets = pano.views[v].detections;
    for (size_t i = 0; i < dets.size(); ++i) {
      if (dets[i].label_handle == handle) return static_cast<int16_t>(base + static_cast<int>(i));
    }
    base += static_cast<int>(dets.size());
  }
  return -1;
}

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

std::vector<std::string> NavigationTargets(const std::vector<sim::ExpertStep>& expert) {
  std::vector<std::string> out(expert.size());
  size_t begin = 0;
  while (begin < expert.size()) {
    size_t end = begin;
    bool interacts = false;
    while (end < expert.size() && expert[end].subgoal == expert[begin].subgoal) {
      interacts = interacts || sim::IsInteraction(expert[end].type);
      ++end;
    }
    if (!interacts) {
      std::string target;
      for (size_t k = end; k < expert.size(); ++k) {
        if (sim::IsInteraction(expert[k].type)) {
          target = expert[k].target_id;  // PutObject names the receptacle
          break;
        }
      }
      for (size_t i = begin; i < end; ++i) out[i] = target;
    }
    begin = end;
  }
  return out;
}

int SceneNumber(const std::string& scene_name) {
  int n = -1;
  constexpr std::string_view kPrefix = "FloorPlan";
  if (scene_name.rfind(kPrefix, 0) == 0 && absl::SimpleAtoi(scene_name.substr(kPrefix.size()), &n)) {
    return n;
  }
  return -1;
}

absl::Status RecordStep(const sim::World& world, const render::RoomGeometry& room, sim::ActionType action,
                        sim::ObjectHandle target, sim::ObjectHandle nav, int instr, DatagenRenderer& r,
                        TrajectoryRecord* out) {
  render::BuildRenderScene(world, room, &r.scene);
  if (absl::Status s =
          render::RenderPanorama(*r.renderer, r.perception, r.scene, render::CameraOf(world), &r.panorama);
      !s.ok()) {
    return s;
  }
  const render::Panorama& pano = r.panorama;
  for (const render::PanoramaView& v : pano.views) {
    out->view_counts.push_back(static_cast<uint8_t>(v.detections.size()));
    for (const render::Detection& d : v.detections) {
      for (float f : d.features) out->features.push_back(model::FloatToHalf(f));
      for (int c : d.box) out->box.push_back(static_cast<int16_t>(c));
      out->area.push_back(static_cast<int32_t>(d.area));
      const sim::Object* o = world.Get(d.label_handle);
      out->cls.push_back(static_cast<uint8_t>(o != nullptr ? o->cls : sim::ObjectClass::kNone));
    }
  }
  out->action.push_back(static_cast<uint8_t>(action));
  out->executed.push_back(static_cast<uint8_t>(action));  // the policy renderer overwrites it
  out->object.push_back(RowOf(pano, target, /*front_only=*/true));
  out->nav_object.push_back(RowOf(pano, nav, /*front_only=*/false));
  const sim::Object* t = world.Get(target != sim::kNoObject ? target : nav);
  out->receptacle.push_back(t != nullptr ? RowOf(pano, t->parent, false) : int16_t{-1});
  out->instr.push_back(static_cast<int16_t>(instr));
  out->yaw_deg.push_back(static_cast<float>(world.agent().yaw));
  out->horizon_deg.push_back(static_cast<float>(world.agent().horizon));
  return absl::OkStatus();
}

absl::Status BeginRecord(const sim::ReplayEpisode& episode, TrajectoryRecord* out) {
  *out = TrajectoryRecord();
  out->name = episode.name;
  out->task_type = sim::TaskTypeName(episode.task.type);
  out->scene = SceneNumber(episode.scene.name);
  out->annotations = episode.annotations;
  if (out->annotations.empty()) out->annotations.push_back({episode.goal, episode.instructions});
  if (episode.expert.empty()) return absl::FailedPreconditionError("the expert has no steps");
  const int subgoals = episode.expert.back().subgoal + 1;
  for (size_t a = 0; a < out->annotations.size(); ++a) {
    const size_t n = out->annotations[a].instructions.size();
    if (n != static_cast<size_t>(subgoals)) {
      return absl::FailedPreconditionError(
          absl::StrCat("annotation ", a, " has ", n, " instructions for ", subgoals, " subgoals"));
    }
  }
  for (size_t i = 1; i < episode.expert.size(); ++i) {
    if (episode.expert[i].subgoal < episode.expert[i - 1].subgoal) {
      return absl::FailedPreconditionError(absl::StrCat("step ", i, ": subgoal ", episode.expert[i].subgoal,
                                                        " after ", episode.expert[i - 1].subgoal));
    }
  }
  return absl::OkStatus();
}

absl::Status FinishRecord(const sim::Episode& e, TrajectoryRecord* out) {
  const sim::EpisodeMetrics m = e.Metrics();
  if (!m.success) {
    return absl::FailedPreconditionError(
        absl::StrCat("goal not met: ", m.goal_met, "/", m.goal_total, " conditions"));
  }
  // the next-instruction label: the next step belongs to a later instruction
  const int steps = out->steps();
  out->instr_end.assign(static_cast<size_t>(steps), 0);
  for (int t = 0; t + 1 < steps; ++t) {
    out->instr_end[static_cast<size_t>(t)] =
        out->instr[static_cast<size_t>(t) + 1] > out->instr[static_cast<size_t>(t)];
  }
  return absl::OkStatus();
}

absl::Status RenderTrajectory(const sim::ReplayEpisode& episode, DatagenRenderer& r, TrajectoryRecord* out) {
  if (absl::Status st = BeginRecord(episode, out); !st.ok()) return st;
  const int subgoals = episode.expert.back().subgoal + 1;
  sim::EpisodeOptions options;
  options.expert_length = static_cast<int>(episode.expert.size());
  auto created = sim::Episode::Create(episode.scene, episode.task, options);
  if (!created.ok()) return absl::FailedPreconditionError(absl::StrCat("load: ", created.status().message()));
  sim::Episode& e = **created;
  const render::RoomGeometry room = render::BuildRoomGeometry(e.world(), episode.scene.reachable);
  const std::vector<std::string> nav_targets = NavigationTargets(episode.expert);
  for (size_t i = 0; i < episode.expert.size(); ++i) {
    const sim::ExpertStep& s = episode.expert[i];
    const bool interaction = sim::IsInteraction(s.type);
    const sim::ObjectHandle target = interaction ? e.world().FindById(s.target_id) : sim::kNoObject;
    const sim::ObjectHandle nav =
        nav_targets[i].empty() ? sim::kNoObject : e.world().FindById(nav_targets[i]);
    if (absl::Status st = RecordStep(e.world(), room, s.type, target, nav, s.subgoal, r, out); !st.ok()) {
      return st;
    }
    sim::Action a;
    a.type = s.type;
    a.object = target;
    const sim::StepOutcome o = e.Step(a);
    if (!o.result.success) {
      return absl::FailedPreconditionError(absl::StrCat("step ", i, " ", sim::ActionName(s.type), ": ",
                                                        sim::ExpertStepFailure(s, target, o.result)));
    }
  }
  if (absl::Status st = RecordStep(e.world(), room, sim::ActionType::kStop, sim::kNoObject, sim::kNoObject,
                                   subgoals, r, out);
      !st.ok()) {
    return st;
  }
  e.Step(sim::Action{sim::ActionType::kStop});
  return FinishRecord(e, out);
}

void ShardBuilder::Add(const TrajectoryRecord& t) {
  const int32_t base = step_dets_.back();
  int32_t at = base;
  for (int s = 0; s < t.steps(); ++s) {
    for (int v = 0; v < render::kPanoramaViews; ++v) at += t.view_counts[static_cast<size_t>(4 * s + v)];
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
  w.AddRaw("step_view_counts", DType::kU8, {steps, render::kPanoramaViews}, Bytes(view_counts_));
  w.AddRaw("step_action", DType::kU8, {steps}, Bytes(action_));
  w.AddRaw("step_executed_action", DType::kU8, {steps}, Bytes(executed_));
  w.AddRaw("step_object", DType::kI16, {steps}, Bytes(object_));
  w.AddRaw("step_nav_object", DType::kI16, {steps}, Bytes(nav_object_));
  w.AddRaw("step_receptacle", DType::kI16, {steps}, Bytes(receptacle_));
  w.AddRaw("step_instr", DType::kI16, {steps}, Bytes(instr_));
  w.AddRaw("step_instr_end", DType::kU8, {steps}, Bytes(instr_end_));
  w.AddRaw("step_agent_yaw_deg", DType::kF32, {steps}, Bytes(yaw_deg_));
  w.AddRaw("step_horizon_deg", DType::kF32, {steps}, Bytes(horizon_deg_));
  w.AddRaw("det_features", DType::kF16, {dets, render::kVisualFeatureDim}, Bytes(features_));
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

}  // namespace embert::sim_worker

#endif  // EMBERT_WITH_RENDERING
