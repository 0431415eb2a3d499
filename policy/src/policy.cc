#include "embert/policy/policy.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "rules.h"

namespace embert::policy {

struct StepPolicy::Impl {
  Impl(const model::ModelConfig& c, const PolicyOptions& o)
      : kinds(c), words(c.object_tag_classes, c.object_tag_targets), rules(internal::MakeRules(o)) {}
  model::ActionKinds kinds;
  ClassWords words;
  std::vector<std::unique_ptr<internal::Rule>> rules;

  // the rule that decides a step after a reported failure; null when the network does
  const internal::Rule* Taker(const model::ModelConfig& c, const PolicyState& s, const Outcome& o) const {
    if (!o.reported || o.succeeded || s.last_action < 0) return nullptr;
    for (const auto& r : rules) {
      if (r->Takes(c, kinds, s, o)) return r.get();
    }
    return nullptr;
  }
};

bool Decision::revised_by(std::string_view rule) const {
  return std::any_of(revisions.begin(), revisions.end(), [&](const Revision& r) { return r.rule == rule; });
}

StepPolicy::StepPolicy(const model::ModelConfig& config, const PolicyOptions& options)
    : config_(config), options_(options), impl_(std::make_unique<Impl>(config, options)) {}
StepPolicy::~StepPolicy() = default;

absl::StatusOr<std::unique_ptr<StepPolicy>> StepPolicy::Create(const model::ModelConfig& config,
                                                               const PolicyOptions& options) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  return std::unique_ptr<StepPolicy>(new StepPolicy(config, options));
}

PolicyState StepPolicy::NewState(std::string goal, std::vector<std::string> instructions) const {
  PolicyState s;
  s.goal = std::move(goal);
  s.instructions = std::move(instructions);
  s.tried.assign(static_cast<size_t>(config_.objects_per_view[0]), 0);
  return s;
}

absl::StatusOr<bool> StepPolicy::NeedsNetwork(const PolicyState& state, const Outcome& outcome) const {
  // before the failure's checks, which name the action
  if (outcome.action < -1 || outcome.action >= config_.num_actions()) {
    return absl::InvalidArgumentError(
        absl::StrCat("outcome action = ", outcome.action, " is not a model action"));
  }
  if (outcome.reported && !outcome.succeeded) {
    if (state.last_action < 0) {
      return absl::FailedPreconditionError(
          "last_action_result reports a failure, but the session has taken no step yet");
    }
    if (outcome.action >= 0 && outcome.action != state.last_action) {
      return absl::FailedPreconditionError(absl::StrCat(
          "last_action_result reports a failure of ", config_.actions[static_cast<size_t>(outcome.action)],
          ", but the session's last action is ", config_.actions[static_cast<size_t>(state.last_action)]));
    }
  }
  return impl_->Taker(config_, state, outcome) == nullptr;
}

absl::Status StepPolicy::Decide(PolicyState& s, const Outcome& outcome, const Observation& obs,
                                const model::StepOutput* network, Decision* d) const {
  const internal::Rule* taker = impl_->Taker(config_, s, outcome);
  if ((taker == nullptr) != (network != nullptr)) {
    return absl::FailedPreconditionError(network == nullptr
                                             ? "Decide: the step needs the network's output"
                                             : "Decide: a rule decides this step without the network");
  }
  // what happened to the last action, and where the agent now stands
  if (s.last_action >= 0) {
    if (!outcome.reported) {
      s.memory.Forget();  // the agent may or may not have moved or taken something
    } else {
      // what the client carried out: its report when it names the action, else the session's choice
      const int done = outcome.action >= 0 ? outcome.action : s.last_action;
      s.memory.Record(config_.actions[static_cast<size_t>(done)], s.last_yaw_deg, s.last_horizon_deg,
                      outcome.succeeded, outcome.succeeded ? "" : FailureReasonName(outcome.reason),
                      done == s.last_action ? s.last_object_tag : -1);
    }
  }
  s.memory.Arrive(obs.agent_yaw_deg);

  d->step = s.steps;
  d->revisions.clear();
  if (network != nullptr) {
    s.last_network = *network;
    s.last_front_count = std::clamp(obs.front_detections, 0, config_.objects_per_view[0]);
    d->network = true;
    d->action = network->action;
    d->object = network->object;
    d->instruction_index = network->instruction_index;
    d->next_instruction = network->instruction_index + (network->advanced ? 1 : 0);
  } else {
    d->network = false;
    d->action = s.last_action;
    // the failed choice: the object the failed step acted on (a recovery's
    // retry acts on another than the network step's)
    d->object =
        s.last_object_index >= 0
            ? model::ObjectChoice{0, s.last_object_index,
                                  FrontObjectProb(config_, s.last_network.object_logits, s.last_object_index)}
            : s.last_network.object;
    d->instruction_index = s.instruction;
    d->next_instruction = s.instruction;
  }
  internal::RuleContext c{config_, impl_->kinds, impl_->words, obs, s.last_network, {}};
  if (taker != nullptr) {
    thread_local std::vector<uint8_t> allowed;
    for (const auto& r : impl_->rules) {
      if (r->LimitRetries(c, s, &allowed)) {
        c.retry_allowed = allowed;
        break;
      }
    }
    taker->Recover(c, s, outcome, *d);
    c.retry_allowed = {};
  }
  for (const auto& r : impl_->rules) r->Revise(c, s, *d);

  if (network != nullptr) {
    // the objects a recovery of this step starts from: the one it acted on
    s.last_network.object = d->object;
    std::fill(s.tried.begin(), s.tried.end(), 0);
    if (d->object.view == 0 && d->object.index >= 0 && d->object.index < static_cast<int>(s.tried.size())) {
      s.tried[static_cast<size_t>(d->object.index)] = 1;
    }
  }
  const bool front = impl_->kinds.interaction(d->action) && d->object.view == 0 && d->object.index >= 0;
  s.last_object_index = front ? d->object.index : -1;
  s.last_object_tag = front && static_cast<size_t>(d->object.index) < s.last_network.object_tags.size()
                          ? s.last_network.object_tags[static_cast<size_t>(d->object.index)]
                          : -1;
  s.last_action = d->action;
  s.last_yaw_deg = obs.agent_yaw_deg;
  s.last_horizon_deg = obs.camera_horizon_deg;
  s.instruction = d->next_instruction;
  ++s.steps;
  return absl::OkStatus();
}

absl::Status ApplyDecision(const model::Model& model, model::Session& session, const Decision& d) {
  if (absl::Status s = model.SetPrevious(session, d.action); !s.ok()) return s;
  if (session.instruction_index() != d.next_instruction) {
    return model.SetInstruction(session, d.next_instruction);
  }
  return absl::OkStatus();
}

absl::Status TakeReportedAction(const model::Model& model, model::Session& session, const PolicyState& state,
                                const Outcome& outcome) {
  if (!outcome.reported || outcome.action < 0 || outcome.action == state.last_action) return absl::OkStatus();
  return model.SetPrevious(session, outcome.action);
}

absl::Status RunStep(const model::Model& model, const StepPolicy& policy, model::Session& session,
                     PolicyState& state, const model::StepInput& input, const Outcome& outcome,
                     model::StepOutput* out, Decision* decision) {
  absl::StatusOr<bool> network = policy.NeedsNetwork(state, outcome);
  if (!network.ok()) return network.status();
  if (absl::Status s = TakeReportedAction(model, session, state, outcome); !s.ok()) return s;
  if (*network) {
    if (absl::Status s = model.Step(session, input, out); !s.ok()) return s;
  } else {
    *out = state.last_network;
  }
  const Observation obs{input.agent_yaw_deg, input.camera_horizon_deg,
                        static_cast<int>(input.views[0].detections.size())};
  if (absl::Status s = policy.Decide(state, outcome, obs, *network ? out : nullptr, decision); !s.ok()) {
    return s;
  }
  return ApplyDecision(model, session, *decision);
}

float FrontObjectProb(const model::ModelConfig& c, const std::vector<float>& object_logits, int index) {
  double sum = 0;
  const float li = object_logits[static_cast<size_t>(index)];
  for (int i = 0; i < c.objects_per_view[0]; ++i) {
    const float l = object_logits[static_cast<size_t>(i)];
    if (std::isfinite(l)) sum += std::exp(static_cast<double>(l) - li);
  }
  return static_cast<float>(1.0 / sum);
}

}  // namespace embert::policy
