#include "embert/client/dagger_rollout.h"

#include <array>
#include <random>
#include <string>
#include <utility>

#include "absl/strings/str_cat.h"
#include "embert/client/episode_loop.h"
#include "embert/model/safetensors.h"
#include "embert/panorama/panorama.h"
#include "embert/sim/action.h"
#include "embert/sim/object_class.h"

namespace embert::client {
namespace {

using datagen::TrajectoryRecord;

// the row of the detection labelled `id` counted from the front view's first:
// in the front view only, or in any view; -1 for none
int16_t RowOf(const v1::Panorama& p, const std::string& id, bool front_only) {
  if (id.empty()) return -1;
  int base = 0;
  for (int v = 0; v < (front_only ? 1 : p.views_size()); ++v) {
    const v1::PanoramaView& view = p.views(v);
    for (int i = 0; i < view.detections_size(); ++i) {
      if (view.detections(i).label().object_id() == id) return static_cast<int16_t>(base + i);
    }
    base += view.detections_size();
  }
  return -1;
}

// the simulator's class number of a labelled detection (kNone for no object)
uint8_t ClassOf(const v1::DetectionLabel& label) {
  if (label.object_id().empty()) return static_cast<uint8_t>(sim::ObjectClass::kNone);
  absl::StatusOr<sim::ObjectClass> c = sim::ClassFromName(label.object_class());
  return static_cast<uint8_t>(c.ok() ? *c : sim::ObjectClass::kNone);
}

// every detection of `p` as the shard's rows
void RecordDetections(const v1::Panorama& p, TrajectoryRecord* out) {
  for (const v1::PanoramaView& v : p.views()) {
    out->view_counts.push_back(static_cast<uint8_t>(v.detections_size()));
    for (const v1::Detection& d : v.detections()) {
      for (float f : d.features()) out->features.push_back(model::FloatToHalf(f));
      for (int c : panorama::PixelsFromWireBox(d.box())) out->box.push_back(static_cast<int16_t>(c));
      int64_t area = 0;  // the mask's pixels
      for (int k = 1; k < d.mask().rle_size(); k += 2) area += d.mask().rle(k);
      out->area.push_back(static_cast<int32_t>(area));
      out->cls.push_back(ClassOf(d.label()));
    }
  }
}

// one state: its detections and the expert's label for it
void RecordStep(const v1::Panorama& p, const v1::GetExpertActionResponse& label, sim::ActionType action,
                TrajectoryRecord* out) {
  RecordDetections(p, out);
  const bool interaction = label.on_plan() && sim::IsInteraction(action);
  out->action.push_back(static_cast<uint8_t>(action));
  out->executed.push_back(static_cast<uint8_t>(action));
  out->object.push_back(RowOf(p, interaction ? label.object_id() : "", /*front_only=*/true));
  out->nav_object.push_back(RowOf(p, label.navigation_object_id(), false));
  out->receptacle.push_back(RowOf(p, label.receptacle_object_id(), false));
  out->instr.push_back(static_cast<int16_t>(label.instruction_index()));
  out->yaw_deg.push_back(p.agent_yaw_deg());
  out->horizon_deg.push_back(p.camera_horizon_deg());
}

absl::Status Drop(int t, absl::string_view why) {
  return absl::FailedPreconditionError(absl::StrCat("step ", t, ": ", why));
}

// the action a wire name stands for; Stop for an empty one (an unspecified action)
absl::StatusOr<sim::ActionType> SimAction(const std::string& name) {
  if (name.empty()) return sim::ActionType::kStop;
  return sim::ActionFromName(name);
}

// a rollout's state between its steps
struct Rollout {
  const Endpoints& ep;
  const RolloutOptions& o;
  TrajectoryRecord* out;
  TimeSplit time{};
  int retries = 0;
  EpisodeLoop loop{ep, &time, &retries};
  int expert_steps = 0;
  std::mt19937_64 rng{};
  std::uniform_real_distribution<double> coin{0.0, 1.0};
  v1::StepRequest step{};  // carries the last action's result to embertd
};

// CreateEpisode (labels on, the simulator's widest limits) and CreateSession; the record's head
absl::Status Begin(Rollout& r, v1::Observation* first) {
  EpisodeRunOptions eo;
  eo.task = r.o.task;
  eo.annotation = r.o.annotation;
  eo.max_steps = 1000;  // the rollout keeps its own limit below these
  eo.max_failures = 1000;
  eo.details = true;
  absl::StatusOr<v1::CreateEpisodeRequest> create = EpisodeRequest(eo);
  if (!create.ok()) return create.status();
  v1::CreateEpisodeResponse episode;
  if (absl::Status s = r.loop.OpenEpisode(*std::move(create), &episode); !s.ok()) return s;
  r.expert_steps = static_cast<int>(episode.expert_steps());
  if (r.expert_steps == 0) return absl::FailedPreconditionError("the expert has no steps");
  if (absl::Status s = r.loop.OpenSession(episode, r.o.policy, {}); !s.ok()) return s;
  const size_t slash = r.o.task.find('/');
  r.out->name = slash == std::string::npos ? r.o.task : r.o.task.substr(slash + 1);
  r.out->task_type = episode.task_type();
  r.out->scene = datagen::SceneNumber(episode.scene());
  r.out->annotations = {{episode.goal(), {episode.instructions().begin(), episode.instructions().end()}}};
  *first = std::move(*episode.mutable_observation());
  return absl::OkStatus();
}

// the expert's label for the current state; a state it cannot label drops the trajectory
absl::Status Label(Rollout& r, int t, v1::GetExpertActionResponse* label, sim::ActionType* type) {
  absl::Status s = r.loop.ExpertAction(label);
  if (absl::IsFailedPrecondition(s)) return Drop(t, s.message());
  if (!s.ok()) return s;
  if (t == 0 && !label->plan_failure().empty()) return absl::FailedPreconditionError(label->plan_failure());
  absl::StatusOr<sim::ActionType> a = SimAction(label->action_name());
  if (!a.ok()) return absl::InternalError(absl::StrCat("embert-sim: ", a.status().message()));
  *type = *a;
  return absl::OkStatus();
}

// the policy's proposal on `obs` (moved into the Step request)
absl::Status Propose(Rollout& r, int t, v1::Observation& obs, v1::Action* action, sim::ActionType* type) {
  *r.step.mutable_panorama() = std::move(*obs.mutable_panorama());
  panorama::FitPanorama(r.ep.model.objects_per_view, r.step.mutable_panorama());
  v1::StepResponse out;
  if (absl::Status s = r.loop.Step(t, &r.step, &out); !s.ok()) return s;
  *action = out.action() == v1::ACTION_UNSPECIFIED ? v1::ACTION_STOP : out.action();
  absl::StatusOr<sim::ActionType> a =
      SimAction(out.action() == v1::ACTION_UNSPECIFIED ? "" : out.action_name());
  if (!a.ok()) return absl::InternalError(absl::StrCat("embertd: ", a.status().message()));
  *type = *a;
  return absl::OkStatus();
}

// the goal is met and the annotation has one instruction per subgoal (the last label's index)
absl::Status Finish(const v1::ActResponse& last, TrajectoryRecord* out) {
  const v1::EpisodeMetrics& m = last.metrics();
  if (!m.success()) {
    return absl::FailedPreconditionError(absl::StrCat("goal not met: ", m.goal_conditions_met(), "/",
                                                      m.goal_conditions_total(), " conditions"));
  }
  const size_t subgoals = static_cast<size_t>(out->instr.back());
  if (out->annotations[0].instructions.size() != subgoals) {
    return absl::FailedPreconditionError(absl::StrCat("the annotation has ",
                                                      out->annotations[0].instructions.size(),
                                                      " instructions for ", subgoals, " subgoals"));
  }
  datagen::SetInstructionEnds(out);
  return absl::OkStatus();
}

}  // namespace

absl::Status RunRollout(const Endpoints& endpoints, const RolloutOptions& options, TrajectoryRecord* out) {
  *out = TrajectoryRecord();
  Rollout r{endpoints, options, out};
  r.rng.seed(options.seed);
  v1::Observation obs;
  if (absl::Status s = Begin(r, &obs); !s.ok()) return s;
  const int n = r.expert_steps;
  const int free_steps = options.free_steps > 0 ? options.free_steps : 2 * n + 20;
  const int max_steps = free_steps + 4 * n + 100;
  v1::ActResponse act;
  for (int t = 0;; ++t) {
    if (t >= max_steps)
      return absl::FailedPreconditionError(
          absl::StrCat("the rollout did not finish in ", max_steps, " steps"));
    v1::GetExpertActionResponse label;
    sim::ActionType label_type = sim::ActionType::kStop, proposal_type = sim::ActionType::kStop;
    if (absl::Status s = Label(r, t, &label, &label_type); !s.ok()) return s;
    RecordStep(obs.panorama(), label, label_type, out);
    v1::Action proposal = v1::ACTION_STOP;
    if (absl::Status s = Propose(r, t, obs, &proposal, &proposal_type); !s.ok()) return s;
    // the coin is thrown only for a navigation proposal within the free steps
    const bool use_model =
        t < free_steps && sim::IsNavigation(proposal_type) && r.coin(r.rng) >= options.beta;
    const sim::ActionType exec = use_model ? proposal_type : label_type;
    out->executed.back() = static_cast<uint8_t>(exec);
    v1::ActRequest req;
    req.set_action(use_model ? proposal : label.action());
    if (exec == label_type && label.on_plan() && sim::IsInteraction(label_type))
      req.set_object_id(label.object_id());
    absl::Status s = r.loop.Act(t, &req, &act);
    if (absl::IsNotFound(s) && !req.object_id().empty()) return Drop(t, s.message());
    if (!s.ok()) return s;
    if (exec == sim::ActionType::kStop) break;
    if (!act.result().success() && !use_model) {
      return Drop(t, absl::StrCat("the expert's ", sim::ActionName(exec),
                                  " failed: ", FailureReasonName(act.result().failure_reason())));
    }
    if (act.done()) return Drop(t, "the simulator's step or failure limit ended the episode");
    *r.step.mutable_last_action_result() = act.result();
    obs = std::move(*act.mutable_observation());
  }
  return Finish(act, out);
}

}  // namespace embert::client
