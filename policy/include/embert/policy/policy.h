// The agent's policy: what turns the network's choices into a session's steps.
//
//   auto policy = embert::policy::StepPolicy::Create(model.config(), *Preset("embert"));
//   PolicyState state = policy->NewState(goal, instructions);   // "stop." included
//   Decision d;
//   RunStep(model, *policy, session, state, input, outcome, &out, &d);
//
// EmBERT's network (embert/model) returns, at each step, its action and object
// (model::StepOutput). A StepPolicy is a list of named rules (rules.h) that
// may decide a step without the network (after a reported failure: the
// obstacle rule and the interaction recovery of DESIGN §3) or revise the
// network's choice. Every change is a Revision of the step's Decision: the
// rule, what it did, and the choice before it. Presets name the rule sets:
//   - "embert": the paper's procedure, the network with the obstacle rule it
//     takes from MOCA and the released code's interaction recovery. The
//     default everywhere.
//   - "guided": every rule of this library, written for ALFRED's tasks.
//   - "network": the network's choices alone.
//
// A StepPolicy is immutable and safe to share between threads; a PolicyState
// is one session's and is not. Nothing here allocates on a step beyond the
// Decision's revisions and the state's copy of the network output.
#ifndef EMBERT_POLICY_POLICY_H_
#define EMBERT_POLICY_POLICY_H_

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "embert/model/config.h"
#include "embert/model/model.h"
#include "embert/policy/failure.h"
#include "embert/policy/options.h"
#include "embert/policy/outcome_memory.h"

namespace embert::policy {

// What the request says happened to the session's previous action.
struct Outcome {
  bool reported = false;  // false: nothing is known of it
  bool succeeded = false;
  // The model action the client carried out: -1 for the one the session
  // returned. On a success it may differ (another controller acted); on a
  // failure it must not.
  int action = -1;
  FailureReason reason = FailureReason::kNone;
};

// The pose of this step's panorama and the size of its front view.
struct Observation {
  float agent_yaw_deg = 0;
  float camera_horizon_deg = 0;
  int front_detections = 0;  // detections in the front view
};

// One change a rule made. `rule` and `detail` point at static strings.
struct Revision {
  std::string_view rule;
  std::string_view detail;
  int action = 0;              // the choice before the change
  model::ObjectChoice object;  // its object (view -1: none)
};

// The step as the policy decided it.
struct Decision {
  int step = 0;         // 0-based index among the session's steps (recoveries included)
  bool network = true;  // false: a rule decided it without the network
  int action = 0;       // index into the model's actions
  model::ObjectChoice object;
  int instruction_index = 0;        // the instruction this step used
  int next_instruction = 0;         // the instruction the next step uses
  std::vector<Revision> revisions;  // in the order the rules ran

  bool advanced() const { return next_instruction != instruction_index; }
  bool revised_by(std::string_view rule) const;
};

// One session's policy state: the outcome memory, the last network output (a
// recovery chooses from it), the objects tried since, and each rule's
// counters. Serialise it with the session.
struct PolicyState {
  std::string goal;
  std::vector<std::string> instructions;  // "stop." included
  int steps = 0;                          // decisions made so far
  int instruction = 0;                    // the instruction the next step uses

  // the last decision
  int last_action = -1;  // -1 before the first step
  float last_yaw_deg = 0;
  float last_horizon_deg = 0;
  int last_object_index = -1;  // the front-view detection the last interaction acted on
  int last_object_tag = -1;    // its tag class (-1: none, or not known)

  // the last network step's output, with the object the step acted on
  model::StepOutput last_network;
  int last_front_count = 0;    // front-view detections at that step
  std::vector<uint8_t> tried;  // [front] 1: an interaction since that step acted on it

  OutcomeMemory memory;
  int stops_grounded = 0;               // early_stop
  int instruction_at = 0;               // instruction_stall: the instruction of the last step,
  int instruction_steps = 0;            // the steps at it,
  bool instruction_interacted = false;  // and whether one was an interaction

  size_t bytes() const;

  // The whole state as bytes, and back; Parse refuses bytes that are not a
  // state of a model with `config` (INVALID_ARGUMENT naming what is wrong).
  std::string Serialize() const;
  static absl::StatusOr<PolicyState> Parse(std::string_view bytes, const model::ModelConfig& config);
};

class Rule;

class StepPolicy {
 public:
  // INVALID_ARGUMENT (from options.Validate()) on a bad option.
  static absl::StatusOr<std::unique_ptr<StepPolicy>> Create(const model::ModelConfig& config,
                                                            const PolicyOptions& options);
  ~StepPolicy();
  StepPolicy(const StepPolicy&) = delete;
  StepPolicy& operator=(const StepPolicy&) = delete;

  const PolicyOptions& options() const { return options_; }
  const model::ModelConfig& config() const { return config_; }

  // A fresh session's state; `instructions` as the model session has them
  // ("stop." included).
  PolicyState NewState(std::string goal, std::vector<std::string> instructions) const;

  // Whether this step needs the network: false when a rule decides it from
  // the reported failure alone. FAILED_PRECONDITION when `outcome` does not
  // fit the state (a failure before any step, or of another action than the
  // session returned). Changes nothing.
  absl::StatusOr<bool> NeedsNetwork(const PolicyState& state, const Outcome& outcome) const;

  // Records `outcome` in the state and decides the step: from `network`, the
  // network's output for this step, or, when NeedsNetwork said false and
  // `network` is null, by the rule that takes the failure. Then every rule
  // may revise it. Call NeedsNetwork first.
  absl::Status Decide(PolicyState& state, const Outcome& outcome, const Observation& observation,
                      const model::StepOutput* network, Decision* decision) const;

 private:
  StepPolicy(const model::ModelConfig& config, const PolicyOptions& options);

  model::ModelConfig config_;
  PolicyOptions options_;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Tells the model session what the policy decided: the previous action the
// next step reads and the instruction it uses.
absl::Status ApplyDecision(const model::Model& model, model::Session& session, const Decision& decision);

// When the client reports carrying out another action than the session's
// last decision (a DAgger rollout's expert step; outcome.action), that action
// becomes the previous action the model's next step reads. The policy's own
// state keeps its decision.
absl::Status TakeReportedAction(const model::Model& model, model::Session& session, const PolicyState& state,
                                const Outcome& outcome);

// One whole step in process: NeedsNetwork, TakeReportedAction, Model::Step when needed, Decide,
// ApplyDecision. `out` receives the network's output (for a recovery, the
// last network step's, as the decision reuses it).
absl::Status RunStep(const model::Model& model, const StepPolicy& policy, model::Session& session,
                     PolicyState& state, const model::StepInput& input, const Outcome& outcome,
                     model::StepOutput* out, Decision* decision);

// The probability of front-view detection `index` under the softmax over the
// front view's real detections, from StepOutput.object_logits (slot order).
float FrontObjectProb(const model::ModelConfig& config, const std::vector<float>& object_logits, int index);

}  // namespace embert::policy

#endif  // EMBERT_POLICY_POLICY_H_
