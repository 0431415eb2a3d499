#include "embert/server/convert.h"

#include <cctype>

#include "absl/strings/str_cat.h"

// the policy library's FailureReason has the wire numbers (common.proto)
static_assert(static_cast<int>(embert::policy::FailureReason::kBlocked) ==
              embert::v1::FAILURE_REASON_BLOCKED);
static_assert(static_cast<int>(embert::policy::FailureReason::kNoKnife) ==
              embert::v1::FAILURE_REASON_NO_KNIFE);
static_assert(static_cast<int>(embert::policy::FailureReason::kEpisodeOver) ==
              embert::v1::FAILURE_REASON_EPISODE_OVER);
static_assert(embert::policy::kNumFailureReasons == embert::v1::FailureReason_ARRAYSIZE);

namespace embert::server {
namespace {

void FillChoice(const model::ObjectChoice& c, const v1::Panorama& p, v1::ObjectChoice* out) {
  out->set_view(static_cast<uint32_t>(c.view));
  out->set_detection(static_cast<uint32_t>(c.index));
  out->set_prob(c.prob);
  *out->mutable_box() = p.views(c.view).detections(c.index).box();
}

// a choice the model made that names a detection of this panorama
bool Present(const model::ObjectChoice& c, const v1::Panorama& p) {
  return c.view >= 0 && c.view < p.views_size() && c.index >= 0 &&
         c.index < p.views(c.view).detections_size();
}

}  // namespace

absl::Status OutcomeFromRequest(const v1::StepRequest& request, const model::ModelConfig& config,
                                policy::Outcome* out, bool* reason_known) {
  *out = policy::Outcome{};
  if (reason_known != nullptr) *reason_known = true;
  if (!request.has_last_action_result()) return absl::OkStatus();
  const v1::ActionResult& r = request.last_action_result();
  out->reported = true;
  out->succeeded = r.success();
  bool known = true;
  const policy::FailureReason reason = policy::FailureReasonFromNumber(r.failure_reason(), &known);
  if (reason_known != nullptr) *reason_known = known;
  out->reason = r.success() ? policy::FailureReason::kNone : reason;
  if (r.action() == v1::ACTION_UNSPECIFIED) return absl::OkStatus();
  for (int a = 0; a < config.num_actions(); ++a) {
    if (ActionFromName(config.actions[static_cast<size_t>(a)]) == r.action()) out->action = a;
  }
  if (out->action < 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "last_action_result.action = ", static_cast<int>(r.action()), " is not one of the model's actions"));
  }
  return absl::OkStatus();
}

v1::Action ActionFromName(const std::string& name) {
  // CamelCase -> ACTION_UPPER_SNAKE
  std::string e = "ACTION";
  for (char c : name) {
    if (std::isupper(static_cast<unsigned char>(c))) e += '_';
    e += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  }
  v1::Action a = v1::ACTION_UNSPECIFIED;
  if (!v1::Action_Parse(e, &a)) return v1::ACTION_UNSPECIFIED;
  return a;
}

void StepOutputToResponse(const model::StepOutput& out, const policy::Decision& d, const v1::Panorama& p,
                          const model::ModelConfig& config, const std::vector<std::string>& instructions,
                          bool include_tensors, v1::StepResponse* r) {
  const auto name_of = [&](int a) {
    return a >= 0 && a < config.num_actions() ? config.actions[static_cast<size_t>(a)] : std::string();
  };
  r->set_step(static_cast<uint32_t>(d.step));
  const std::string name = name_of(d.action);
  r->set_action(ActionFromName(name));
  r->set_action_name(name);
  r->mutable_action_probs()->Assign(out.action_probs.begin(), out.action_probs.end());
  if (Present(d.object, p)) FillChoice(d.object, p, r->mutable_object());
  if (Present(out.navigation_target, p)) {
    FillChoice(out.navigation_target, p, r->mutable_navigation_target());
  }
  if (Present(out.receptacle, p)) FillChoice(out.receptacle, p, r->mutable_receptacle());
  r->set_instruction_index(static_cast<uint32_t>(d.instruction_index));
  if (d.instruction_index >= 0 && d.instruction_index < static_cast<int>(instructions.size())) {
    r->set_instruction(instructions[static_cast<size_t>(d.instruction_index)]);
  }
  r->set_advanced(d.advanced());
  r->set_next_instruction_prob(out.next_instruction_prob);
  for (const policy::Revision& rev : d.revisions) {
    v1::StepRevision* v = r->add_revisions();
    v->set_rule(std::string(rev.rule));
    v->set_detail(std::string(rev.detail));
    const std::string before = name_of(rev.action);
    v->set_action(ActionFromName(before));
    v->set_action_name(before);
    if (Present(rev.object, p)) FillChoice(rev.object, p, v->mutable_object());
  }
  if (include_tensors) {
    r->mutable_action_logits()->Assign(out.action_logits.begin(), out.action_logits.end());
    r->mutable_object_logits()->Assign(out.object_logits.begin(), out.object_logits.end());
    r->mutable_receptacle_logits()->Assign(out.receptacle_logits.begin(), out.receptacle_logits.end());
    r->mutable_state()->Assign(out.state.begin(), out.state.end());
    r->set_next_instruction_logit(out.next_instruction_logit);
  }
}

}  // namespace embert::server
