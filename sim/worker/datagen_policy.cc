// DAgger rollouts for `embert-sim datagen --policy`: a model drives the agent
// (mixed with the expert), and every state it reaches is labelled by the
// corrective expert (datagen_shard.h).
// (built only with EMBERT_WITH_RENDERING: it renders)
#ifdef EMBERT_WITH_RENDERING
#include <algorithm>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "datagen_shard.h"
#include "embert/panorama/panorama.h"
#include "embert/sim/corrective_expert.h"
#include "embert/sim/render/world_scene.h"
#include "service/observation.h"

namespace embert::sim_worker {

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
  absl::StatusOr<std::unique_ptr<sim::CorrectiveExpert>> corrective = sim::CorrectiveExpert::Create(episode);
  if (!corrective.ok())
    return absl::FailedPreconditionError(absl::StrCat("load: ", corrective.status().message()));
  sim::CorrectiveExpert& teacher = **corrective;
  if (!teacher.first_failure().empty()) return absl::FailedPreconditionError(teacher.first_failure());
  const std::vector<std::string> nav_targets = NavigationTargets(expert);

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
  const sim::render::RoomGeometry room = sim::render::BuildRoomGeometry(e.world(), episode.scene.reachable);
  const int free_steps = policy.free_steps > 0 ? policy.free_steps : 2 * static_cast<int>(n) + 20;
  const int max_steps = free_steps + 4 * static_cast<int>(n) + 100;
  std::mt19937_64 rng(policy.seed);
  std::uniform_real_distribution<double> coin(0.0, 1.0);
  const policy::StepPolicy& rules = *policy.policy;
  policy::PolicyState state = rules.NewState(ann.goal, [&] {
    std::vector<std::string> v = ann.instructions;
    v.push_back("stop.");
    return v;
  }());
  v1::Panorama wire;              // the observation as embert-sim serves it,
  panorama::PanoramaInput input;  // and as the client and embertd pass it on
  model::StepOutput mo;
  policy::Decision decision;
  policy::Outcome outcome;  // of the last action, as a client reports it to embertd
  for (int t = 0;; ++t) {
    if (t >= max_steps) {
      return absl::FailedPreconditionError(
          absl::StrCat("the rollout did not finish in ", max_steps, " steps"));
    }
    const sim::AgentPose pose = e.world().agent();
    // the label: the expert's step on its path, else the way back to it
    absl::StatusOr<sim::CorrectiveExpert::Label> labelled = teacher.Next(pose);
    if (!labelled.ok())
      return absl::FailedPreconditionError(absl::StrCat("step ", t, ": ", labelled.status().message()));
    const size_t i = static_cast<size_t>(labelled->plan_index);
    const sim::ActionType label = labelled->step.type;
    const bool interaction = labelled->on_plan && sim::IsInteraction(label);
    const sim::ObjectHandle target =
        interaction ? e.world().FindById(labelled->step.target_id) : sim::kNoObject;
    sim::ObjectHandle nav_target = sim::kNoObject;
    if (i < n && !interaction) {
      const std::string& id = nav_targets[i].empty() ? expert[i].target_id : nav_targets[i];
      if (!id.empty()) nav_target = e.world().FindById(id);
    }
    if (absl::Status st =
            RecordStep(e.world(), room, label, target, nav_target, labelled->step.subgoal, r, out);
        !st.ok())
      return st;

    // the model's proposal, as embertd makes it: the network through the session's policy
    PanoramaToWire(r.panorama, e.world(), ObserveOptions{}, &wire);
    panorama::FitPanorama(c.objects_per_view, &wire);
    panorama::PanoramaToStepInput(wire, &input);
    if (absl::Status ms = policy::RunStep(m, rules, *session, state, input.input, outcome, &mo, &decision);
        !ms.ok()) {
      return absl::InternalError(absl::StrCat("step ", t, ": model: ", ms.message()));
    }
    const sim::ActionType proposal = sim_of[static_cast<size_t>(decision.action)];
    const bool use_model = t < free_steps && sim::IsNavigation(proposal) && coin(rng) >= policy.beta;
    const sim::ActionType exec = use_model ? proposal : label;
    if (exec != proposal) {
      const int idx = model_of[static_cast<size_t>(exec)];
      if (idx < 0)
        return absl::InvalidArgumentError(absl::StrCat("the model has no action ", sim::ActionName(exec)));
      if (absl::Status st = m.SetPrevious(*session, idx); !st.ok()) return st;
    }
    out->executed.back() = static_cast<uint8_t>(exec);

    sim::Action a;
    a.type = exec;
    a.object = exec == label ? target : sim::kNoObject;
    const sim::StepOutcome o = e.Step(a);
    if (exec == sim::ActionType::kStop) break;
    if (!o.result.success && !use_model) {
      return absl::FailedPreconditionError(absl::StrCat("step ", t, ": the expert's ", sim::ActionName(exec),
                                                        " failed: ", sim::FailureName(o.result.reason)));
    }
    teacher.Observe(pose, exec, a.object != sim::kNoObject ? labelled->step.target_id : "", o.result.success,
                    e.world().agent());
    outcome.reported = true;
    outcome.succeeded = o.result.success;
    outcome.action = model_of[static_cast<size_t>(exec)];
    // the policy library's reasons have the simulator's numbers (embert/policy/failure.h)
    bool known = true;
    outcome.reason = policy::FailureReasonFromNumber(static_cast<int>(o.result.reason), &known);
  }
  return FinishRecord(e, out);
}

}  // namespace embert::sim_worker

#endif  // EMBERT_WITH_RENDERING
