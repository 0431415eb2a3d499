// The rules of the policy library, one class each (docs/api.md, "Policies").
// A StepPolicy runs the enabled ones in this order:
//   taking a reported failure (the first that takes it decides the step
//   without the network): ReceptacleRule, InteractionRecoveryRule, ObstacleRule;
//   revising every step: KnownFailureRule, LoopEscapeRule,
//   ObjectGroundingRule, EarlyStopRule, InstructionStallRule.
#ifndef EMBERT_POLICY_SRC_RULES_H_
#define EMBERT_POLICY_SRC_RULES_H_

#include <memory>
#include <span>
#include <string_view>
#include <vector>

#include "embert/model/config.h"
#include "embert/model/model.h"
#include "embert/policy/class_words.h"
#include "embert/policy/options.h"
#include "embert/policy/policy.h"

namespace embert::policy::internal {

// What a rule reads at one step besides the session's state.
struct RuleContext {
  const model::ModelConfig& config;
  const model::ActionKinds& kinds;
  const ClassWords& words;
  const Observation& observation;
  // this step's network output, or for a recovery the last network step's
  const model::StepOutput& out;
  // for a recovery: [front] 1 for the objects its retries may take (the
  // rules' LimitRetries); empty when any may
  std::span<const uint8_t> retry_allowed;
};

class Rule {
 public:
  virtual ~Rule() = default;
  virtual std::string_view name() const = 0;
  // Whether this rule decides the step after the reported failure `outcome`
  // of state.last_action, without the network. Changes nothing.
  virtual bool Takes(const model::ModelConfig&, const model::ActionKinds&, const PolicyState&,
                     const Outcome&) const {
    return false;
  }
  // Decides the step it takes; `d` starts as the failed choice.
  virtual void Recover(const RuleContext&, PolicyState&, const Outcome&, Decision&) const {}
  // May revise the decision so far.
  virtual void Revise(const RuleContext&, PolicyState&, Decision&) const {}
  // Restricts the front-view objects a failed interaction's retries may take:
  // true with (*allowed)[i] = 1 for those allowed; false when it does not.
  virtual bool LimitRetries(const RuleContext&, const PolicyState&, std::vector<uint8_t>*) const {
    return false;
  }
};

// The enabled rules of `options`, in the order above.
std::vector<std::unique_ptr<Rule>> MakeRules(const PolicyOptions& options);

// Sets the decision to `action` on `object`, recording the change as `rule`'s `detail`.
void Change(Decision& d, std::string_view rule, std::string_view detail, int action,
            model::ObjectChoice object);

}  // namespace embert::policy::internal

#endif  // EMBERT_POLICY_SRC_RULES_H_
