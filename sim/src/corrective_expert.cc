#include "embert/sim/corrective_expert.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "embert/sim/episode.h"
#include "embert/sim/procgen/navigation.h"
#include "embert/sim/world.h"

namespace embert::sim {

absl::StatusOr<std::unique_ptr<CorrectiveExpert>> CorrectiveExpert::Create(const ReplayEpisode& episode) {
  EpisodeOptions options;
  options.expert_length = static_cast<int>(episode.expert.size());
  options.max_steps = static_cast<int>(episode.expert.size()) + 10;  // the replay's failures do not end it
  options.max_failures = options.max_steps;
  absl::StatusOr<std::unique_ptr<Episode>> created = Episode::Create(episode.scene, episode.task, options);
  if (!created.ok()) return created.status();
  std::unique_ptr<CorrectiveExpert> x(new CorrectiveExpert());
  x->plan_ = episode.expert;
  x->replay_ = std::move(*created);
  // the navigator mirrors the cells free at the start, which no step changes
  x->nav_ = std::make_unique<procgen::Navigator>(x->replay_->world(), episode.scene.reachable);
  Episode& e = *x->replay_;
  const size_t n = x->plan_.size();
  for (size_t i = 0; i < n; ++i) {
    x->poses_.push_back(e.world().agent());
    const ExpertStep& s = x->plan_[i];
    Action a;
    a.type = s.type;
    if (IsInteraction(s.type)) a.object = e.world().FindById(s.target_id);
    const StepOutcome o = e.Step(a);
    if (!o.result.success && x->first_failure_.empty()) {
      x->first_failure_ =
          absl::StrCat("step ", i, " ", ActionName(s.type), ": ", ExpertStepFailure(s, a.object, o.result));
    }
  }
  x->poses_.push_back(e.world().agent());
  x->run_end_.assign(n + 1, n);
  for (size_t i = n; i-- > 0;) x->run_end_[i] = IsNavigation(x->plan_[i].type) ? x->run_end_[i + 1] : i;
  x->subgoals_ = n > 0 ? x->plan_.back().subgoal + 1 : 0;
  x->TakeUp(x->poses_[0]);
  return x;
}

CorrectiveExpert::~CorrectiveExpert() = default;

void CorrectiveExpert::TakeUp(const AgentPose& pose) {
  if (next_ >= plan_.size() || !IsNavigation(plan_[next_].type)) return;
  for (size_t k = next_, end = run_end_[next_]; k <= end; ++k) {
    if (pose == poses_[k]) next_ = k;
  }
}

absl::StatusOr<CorrectiveExpert::Label> CorrectiveExpert::Next(const AgentPose& pose) const {
  if (!off_plan_.empty()) {
    return absl::FailedPreconditionError(
        absl::StrCat(off_plan_, "; the expert has no action for a world that left its plan"));
  }
  const size_t n = plan_.size();
  Label out;
  out.plan_index = static_cast<int>(next_);
  if (pose == poses_[next_]) {
    out.on_plan = true;
    if (next_ < n) {
      out.step = plan_[next_];
    } else {
      out.step.subgoal = subgoals_;  // kStop
    }
    return out;
  }
  // the way back: to the end of this navigation run, or to the next step's pose
  const AgentPose& goal =
      next_ < n && IsNavigation(plan_[next_].type) ? poses_[run_end_[next_]] : poses_[next_];
  absl::StatusOr<std::vector<ActionType>> path = nav_->PathToPose(pose, goal);
  if (!path.ok() || path->empty()) {
    return absl::FailedPreconditionError(absl::StrCat("no way back to the expert's pose before plan step ",
                                                      next_, ": ",
                                                      path.ok() ? "empty path" : path.status().message()));
  }
  out.step.type = path->front();
  out.step.subgoal = next_ < n ? plan_[next_].subgoal : subgoals_;
  return out;
}

void CorrectiveExpert::Observe(const AgentPose& before, ActionType type, const std::string& target_id,
                               bool success, const AgentPose& after) {
  if (!off_plan_.empty() || type == ActionType::kStop) return;
  const size_t n = plan_.size();
  // the plan's step at its pose: a navigation step even when it failed (the way on is then
  // planned from where the agent stands), an interaction once it succeeded on the plan's target
  // (one that failed changed nothing, and the plan's step is still the answer)
  const bool plan_step = next_ < n && before == poses_[next_] && type == plan_[next_].type &&
                         (IsNavigation(type) || (success && target_id == plan_[next_].target_id));
  if (plan_step) {
    ++next_;
  } else if (!IsNavigation(type) && success) {
    off_plan_ =
        absl::StrCat(ActionName(type), " on \"", target_id, "\" changed the world where the plan's step ",
                     next_, " is ", next_ < n ? ActionName(plan_[next_].type) : "Stop");
    return;
  }
  TakeUp(after);
}

std::vector<std::string> NavigationTargets(const std::vector<ExpertStep>& expert) {
  std::vector<std::string> out(expert.size());
  size_t begin = 0;
  while (begin < expert.size()) {
    size_t end = begin;
    bool interacts = false;
    while (end < expert.size() && expert[end].subgoal == expert[begin].subgoal) {
      interacts = interacts || IsInteraction(expert[end].type);
      ++end;
    }
    if (!interacts) {
      std::string target;
      for (size_t k = end; k < expert.size(); ++k) {
        if (IsInteraction(expert[k].type)) {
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

LabelObjects LabelTargets(const World& world, const std::vector<ExpertStep>& plan,
                          const CorrectiveExpert::Label& label) {
  LabelObjects out;
  const size_t i = static_cast<size_t>(label.plan_index);
  const bool interaction = label.on_plan && IsInteraction(label.step.type);
  const ObjectHandle target = interaction ? world.FindById(label.step.target_id) : kNoObject;
  ObjectHandle nav = kNoObject;
  if (i < plan.size() && !interaction) {
    const std::vector<std::string> nav_targets = NavigationTargets(plan);
    const std::string& id = nav_targets[i].empty() ? plan[i].target_id : nav_targets[i];
    if (!id.empty()) nav = world.FindById(id);
    if (nav != kNoObject) out.navigation_object_id = id;
  }
  const Object* t = world.Get(target != kNoObject ? target : nav);
  const Object* parent = t != nullptr ? world.Get(t->parent) : nullptr;
  if (parent != nullptr) out.receptacle_object_id = parent->id;
  return out;
}

}  // namespace embert::sim
