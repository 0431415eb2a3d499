// (built only with EMBERT_WITH_RENDERING: it renders)
#ifdef EMBERT_WITH_RENDERING
#include "datagen_shard.h"

#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "embert/model/safetensors.h"
#include "embert/sim/corrective_expert.h"
#include "embert/sim/episode.h"
#include "embert/sim/render/world_scene.h"
#include "embert/sim/task.h"

namespace embert::sim_worker {
namespace {

namespace render = embert::sim::render;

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

// renders the panorama of the current state into r.panorama and appends its
// detections and the step's labels; `target`: interaction target, `nav`:
// navigation target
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
  out->executed.push_back(static_cast<uint8_t>(action));  // the expert carries out its own label
  out->object.push_back(RowOf(pano, target, /*front_only=*/true));
  out->nav_object.push_back(RowOf(pano, nav, /*front_only=*/false));
  const sim::Object* t = world.Get(target != sim::kNoObject ? target : nav);
  out->receptacle.push_back(t != nullptr ? RowOf(pano, t->parent, false) : int16_t{-1});
  out->instr.push_back(static_cast<int16_t>(instr));
  out->yaw_deg.push_back(static_cast<float>(world.agent().yaw));
  out->horizon_deg.push_back(static_cast<float>(world.agent().horizon));
  return absl::OkStatus();
}

// clears *out and takes the episode's name, scene and annotations, checking
// that every annotation has one instruction per subgoal
absl::Status BeginRecord(const sim::ReplayEpisode& episode, TrajectoryRecord* out) {
  *out = TrajectoryRecord();
  out->name = episode.name;
  out->task_type = sim::TaskTypeName(episode.task.type);
  out->scene = datagen::SceneNumber(episode.scene.name);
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

// checks the goal is met and sets the next-instruction labels
absl::Status FinishRecord(const sim::Episode& e, TrajectoryRecord* out) {
  const sim::EpisodeMetrics m = e.Metrics();
  if (!m.success) {
    return absl::FailedPreconditionError(
        absl::StrCat("goal not met: ", m.goal_met, "/", m.goal_total, " conditions"));
  }
  datagen::SetInstructionEnds(out);
  return absl::OkStatus();
}

}  // namespace

absl::Status RenderTrajectory(const sim::ReplayEpisode& episode, DatagenRenderer& r, TrajectoryRecord* out) {
  if (absl::Status st = BeginRecord(episode, out); !st.ok()) return st;
  const int subgoals = episode.expert.back().subgoal + 1;
  sim::EpisodeOptions options;
  options.expert_length = static_cast<int>(episode.expert.size());
  auto created = sim::Episode::Create(episode.scene, episode.task, options);
  if (!created.ok()) return absl::FailedPreconditionError(absl::StrCat("load: ", created.status().message()));
  sim::Episode& e = **created;
  const render::RoomGeometry room = render::BuildRoomGeometry(e.world(), episode.scene.reachable);
  const std::vector<std::string> nav_targets = sim::NavigationTargets(episode.expert);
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

}  // namespace embert::sim_worker

#endif  // EMBERT_WITH_RENDERING
