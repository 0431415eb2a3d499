// The expert's plan as a policy for every pose the agent can walk to (the
// labels of DAgger rollouts, and GetExpertAction off the expert's path).
//
// Where the agent stands where the expert stood before its next step, the
// answer is that step; elsewhere it is the first step of the shortest way
// back onto the plan: to the end of the current run of navigation steps, or
// to the pose of the next interaction. Observe follows the agent: the plan's
// step carried out at the plan's pose advances the plan (a navigation step
// even when it failed; an interaction once it succeeded on the plan's
// target: a failed one changes nothing, so the answer stays that step), and
// walking onto a later pose of the current navigation run takes the plan up
// there. Only the agent's pose may leave the plan: an interaction the plan
// does not make that succeeds changes the world, and from then on Next says
// so instead of guessing.
#ifndef EMBERT_SIM_CORRECTIVE_EXPERT_H_
#define EMBERT_SIM_CORRECTIVE_EXPERT_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "embert/sim/action.h"
#include "embert/sim/replay.h"
#include "embert/sim/scene_spec.h"

namespace embert::sim {

class Episode;
class World;
namespace procgen {
class Navigator;
}

class CorrectiveExpert {
 public:
  struct Label {
    // The action; target_id only for the plan's own interactions; subgoal:
    // the plan's current subgoal, the number of subgoals once it is done.
    ExpertStep step;
    int plan_index = 0;    // the plan's next step, in [0, plan length]
    bool on_plan = false;  // `step` is the plan's own, not a step back to it
  };

  // Replays the plan in a world of its own, past failed steps as a replay
  // does, to learn the expert's pose before each step. The error is the
  // world's when the scene does not load.
  static absl::StatusOr<std::unique_ptr<CorrectiveExpert>> Create(const ReplayEpisode& episode);
  ~CorrectiveExpert();
  CorrectiveExpert(const CorrectiveExpert&) = delete;
  CorrectiveExpert& operator=(const CorrectiveExpert&) = delete;

  // The label for the agent at `pose`. FailedPrecondition once the world has
  // left the plan, or when no way leads back to it.
  absl::StatusOr<Label> Next(const AgentPose& pose) const;

  // Follows one step the agent carried out: its pose before and after, the
  // action, the id of the object it acted on ("" for none) and its success.
  void Observe(const AgentPose& before, ActionType type, const std::string& target_id, bool success,
               const AgentPose& after);

  int plan_index() const { return static_cast<int>(next_); }
  int plan_length() const { return static_cast<int>(plan_.size()); }
  // "step i Action: why" of the plan's first failed step in the replay; ""
  // when every step succeeded.
  const std::string& first_failure() const { return first_failure_; }

 private:
  CorrectiveExpert() = default;
  void TakeUp(const AgentPose& pose);  // onto a later pose of the current navigation run

  std::vector<ExpertStep> plan_;
  std::vector<AgentPose> poses_;  // [n + 1]: before each step, and after the last
  std::vector<size_t> run_end_;   // [n + 1]: past the run of navigation steps at i; i itself otherwise
  int subgoals_ = 0;
  size_t next_ = 0;  // the plan's next step
  std::string first_failure_;
  std::string off_plan_;             // why the world left the plan; "" while it has not
  std::unique_ptr<Episode> replay_;  // the world the navigator mirrors
  std::unique_ptr<procgen::Navigator> nav_;
};

// The target of the first interaction after each navigation subgoal, per
// expert step ("" for steps of interaction subgoals); a subgoal is a
// navigation subgoal (ALFRED GotoLocation) when it has no interaction step.
std::vector<std::string> NavigationTargets(const std::vector<ExpertStep>& expert);

// The objects a label points at beyond its action, as training labels
// (docs/training.md; "" where there is none): at a step that is not one of
// the plan's interactions, the navigation object (the target its navigation
// subgoal leads to, else the plan step's own target); and the receptacle
// that the interaction target, else the navigation object, is in or on.
struct LabelObjects {
  std::string navigation_object_id;
  std::string receptacle_object_id;
};
LabelObjects LabelTargets(const World& world, const std::vector<ExpertStep>& plan,
                          const CorrectiveExpert::Label& label);

}  // namespace embert::sim

#endif  // EMBERT_SIM_CORRECTIVE_EXPERT_H_
