// DAgger rollouts for `embert-sim datagen --policy`: a model drives the agent
// (mixed with the expert), and every state it reaches is labelled by the
// corrective expert (datagen_shard.h).
// (built only with EMBERT_WITH_RENDERING: it renders)
#ifdef EMBERT_WITH_RENDERING
#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "datagen_shard.h"
#include "embert/sim/procgen/navigation.h"
#include "embert/sim/render/world_scene.h"

namespace embert::sim_worker {
namespace {

namespace render = embert::sim::render;

bool IsNavigation(sim::ActionType a) {
  return a == sim::ActionType::kMoveAhead || a == sim::ActionType::kRotateLeft ||
         a == sim::ActionType::kRotateRight || a == sim::ActionType::kLookUp ||
         a == sim::ActionType::kLookDown;
}

// the model's view of a rendered panorama, as embert run sends it: each view
// cut to the model's objects_per_view, wire boxes (x2, y2 one past the pixels)
struct ModelInput {
  std::vector<model::DetectionInput> dets[model::kNumViews];
  model::StepInput input;

  void Fill(const render::Panorama& pano, const sim::World& world, const model::ModelConfig& c) {
    for (int v = 0; v < model::kNumViews; ++v) {
      const std::vector<render::Detection>& src = pano.views[static_cast<size_t>(v)].detections;
      const size_t keep =
          std::min(src.size(), static_cast<size_t>(c.objects_per_view[static_cast<size_t>(v)]));
      dets[v].resize(keep);
      for (size_t i = 0; i < keep; ++i) {
        const render::Detection& d = src[i];
        dets[v][i] = {static_cast<float>(d.box[0]),
                      static_cast<float>(d.box[1]),
                      static_cast<float>(d.box[2] + 1),
                      static_cast<float>(d.box[3] + 1),
                      d.score,
                      d.features.data()};
      }
      input.views[static_cast<size_t>(v)].detections = dets[v];
    }
    input.agent_yaw_deg = static_cast<float>(world.agent().yaw);
    input.camera_horizon_deg = static_cast<float>(world.agent().horizon);
  }
};

// the expert's pose before each of its steps, and after the last
absl::StatusOr<std::vector<sim::AgentPose>> ExpertPoses(const sim::ReplayEpisode& episode) {
  sim::EpisodeOptions options;
  options.max_steps = static_cast<int>(episode.expert.size()) + 10;
  auto created = sim::Episode::Create(episode.scene, episode.task, options);
  if (!created.ok()) return absl::FailedPreconditionError(absl::StrCat("load: ", created.status().message()));
  sim::Episode& e = **created;
  std::vector<sim::AgentPose> poses;
  for (size_t i = 0; i < episode.expert.size(); ++i) {
    poses.push_back(e.world().agent());
    const sim::ExpertStep& s = episode.expert[i];
    sim::Action a;
    a.type = s.type;
    a.object = sim::IsInteraction(s.type) ? e.world().FindById(s.target_id) : sim::kNoObject;
    const sim::StepOutcome o = e.Step(a);
    if (!o.result.success) return absl::FailedPreconditionError(ExpertFailure(s, i, a.object, o.result));
  }
  poses.push_back(e.world().agent());
  return poses;
}

}  // namespace

absl::Status RenderPolicyTrajectory(const sim::ReplayEpisode& episode, const PolicyRollout& policy,
                                    DatagenRenderer& r, TrajectoryRecord* out) {
  if (absl::Status st = BeginRecord(episode, out); !st.ok()) return st;
  if (policy.annotation < 0 || policy.annotation >= static_cast<int>(out->annotations.size())) {
    return absl::InvalidArgumentError(
        absl::StrCat("annotation ", policy.annotation, " of ", out->annotations.size()));
  }
  out->annotations = {out->annotations[static_cast<size_t>(policy.annotation)]};
  const std::vector<sim::ExpertStep>& expert = episode.expert;
  const size_t n = expert.size();
  absl::StatusOr<std::vector<sim::AgentPose>> poses = ExpertPoses(episode);
  if (!poses.ok()) return poses.status();
  const std::vector<sim::AgentPose>& P = *poses;
  // run_end[i]: for a navigation step, the first step after its run of navigation steps
  std::vector<size_t> run_end(n + 1, n);
  for (size_t i = n; i-- > 0;) run_end[i] = IsNavigation(expert[i].type) ? run_end[i + 1] : i;
  const std::vector<std::string> nav_targets = NavigationTargets(expert);
  const int subgoals = expert.back().subgoal + 1;

  const model::Model& m = *policy.model;
  const model::ModelConfig& c = m.config();
  const sim::Annotation& ann = out->annotations[0];
  absl::StatusOr<model::Session> session = m.NewSession(ann.goal, ann.instructions);
  if (!session.ok()) return absl::InvalidArgumentError(absl::StrCat("session: ", session.status().message()));
  std::vector<int> model_of(sim::kNumActionTypes, -1);  // sim action -> model action index
  std::vector<sim::ActionType> sim_of(static_cast<size_t>(c.num_actions()), sim::ActionType::kStop);
  for (int a = 0; a < c.num_actions(); ++a) {
    absl::StatusOr<sim::ActionType> t = sim::ActionFromName(c.actions[static_cast<size_t>(a)]);
    if (!t.ok())
      return absl::InvalidArgumentError(
          absl::StrCat("model action \"", c.actions[static_cast<size_t>(a)], "\" is not a simulator action"));
    sim_of[static_cast<size_t>(a)] = *t;
    model_of[static_cast<size_t>(*t)] = a;
  }

  sim::EpisodeOptions options;
  options.expert_length = static_cast<int>(n);
  options.max_steps = 1 << 20;  // the rollout keeps its own limits
  options.max_failures = 1 << 20;
  auto created = sim::Episode::Create(episode.scene, episode.task, options);
  if (!created.ok()) return absl::FailedPreconditionError(absl::StrCat("load: ", created.status().message()));
  sim::Episode& e = **created;
  const render::RoomGeometry room = render::BuildRoomGeometry(e.world(), episode.scene.reachable);
  const sim::procgen::Navigator nav(e.world(), episode.scene.reachable);
  const int free_steps = policy.free_steps > 0 ? policy.free_steps : 2 * static_cast<int>(n) + 20;
  const int max_steps = free_steps + 4 * static_cast<int>(n) + 100;
  std::mt19937_64 rng(policy.seed);
  std::uniform_real_distribution<double> coin(0.0, 1.0);
  ModelInput mi;
  model::StepOutput mo;
  bool recover = false;  // the model's own last action failed: the next proposal is Recover's
  size_t i = 0;          // the expert's next step
  for (int t = 0;; ++t) {
    if (t >= max_steps) {
      return absl::FailedPreconditionError(
          absl::StrCat("the rollout did not finish in ", max_steps, " steps"));
    }
    const sim::AgentPose pose = e.world().agent();
    // on the expert's path of the current navigation run: take up the expert there
    if (i < n && IsNavigation(expert[i].type)) {
      for (size_t k = i; k <= run_end[i]; ++k) {
        if (pose == P[k]) i = k;
      }
    }
    // the label: the expert's step on its path, else the way back to it
    sim::ActionType label = sim::ActionType::kStop;
    bool expert_step = false;
    if (i < n && pose == P[i]) {
      label = expert[i].type;
      expert_step = true;
    } else if (i < n || pose != P[n]) {
      const sim::AgentPose& goal = i < n && IsNavigation(expert[i].type) ? P[run_end[i]] : P[i];
      absl::StatusOr<std::vector<sim::ActionType>> path = nav.PathToPose(pose, goal);
      if (!path.ok() || path->empty()) {
        return absl::FailedPreconditionError(absl::StrCat(
            "step ", t,
            ": no way back to the expert's pose: ", path.ok() ? "empty path" : path.status().message()));
      }
      label = path->front();
    }
    const bool interaction = expert_step && sim::IsInteraction(label);
    const sim::ObjectHandle target = interaction ? e.world().FindById(expert[i].target_id) : sim::kNoObject;
    sim::ObjectHandle nav_target = sim::kNoObject;
    if (i < n && !interaction) {
      const std::string& id = nav_targets[i].empty() ? expert[i].target_id : nav_targets[i];
      if (!id.empty()) nav_target = e.world().FindById(id);
    }
    const int instr = i < n ? expert[i].subgoal : subgoals;
    if (absl::Status st = RecordStep(e.world(), room, label, target, nav_target, instr, r, out); !st.ok())
      return st;

    // the model's proposal, as embertd makes it: Recover after its own failed action
    absl::Status ms;
    if (recover) {
      ms = m.Recover(*session, &mo);
    } else {
      mi.Fill(r.panorama, e.world(), c);
      ms = m.Step(*session, mi.input, &mo);
    }
    if (!ms.ok()) return absl::InternalError(absl::StrCat("step ", t, ": model: ", ms.message()));
    const sim::ActionType proposal = sim_of[static_cast<size_t>(mo.action)];
    const bool use_model = t < free_steps && IsNavigation(proposal) && coin(rng) >= policy.beta;
    const sim::ActionType exec = use_model ? proposal : label;
    if (exec != proposal) {
      const int idx = model_of[static_cast<size_t>(exec)];
      if (idx < 0)
        return absl::InvalidArgumentError(absl::StrCat("the model has no action ", sim::ActionName(exec)));
      if (absl::Status st = m.OverridePreviousAction(*session, idx); !st.ok()) return st;
    }
    out->executed.back() = static_cast<uint8_t>(exec);

    sim::Action a;
    a.type = exec;
    a.object = exec == label ? target : sim::kNoObject;
    const sim::StepOutcome o = e.Step(a);
    if (exec == sim::ActionType::kStop) break;
    if (!o.result.success) {
      if (!use_model) {
        return absl::FailedPreconditionError(absl::StrCat("step ", t, ": the expert's ",
                                                          sim::ActionName(exec),
                                                          " failed: ", sim::FailureName(o.result.reason)));
      }
      recover = true;
      continue;
    }
    recover = false;
    if (expert_step && exec == label) ++i;
  }
  return FinishRecord(e, out);
}

}  // namespace embert::sim_worker

#endif  // EMBERT_WITH_RENDERING
