#include "embert/policy/options.h"

#include <array>
#include <charconv>

#include "absl/strings/str_cat.h"

namespace embert::policy {
namespace {

absl::Status CheckRange(std::string_view key, int value, int lo, int hi) {
  if (value < lo || value > hi) {
    return absl::InvalidArgumentError(
        absl::StrCat("policy option ", std::string(key), " = ", value, " is outside [", lo, ", ", hi, "]"));
  }
  return absl::OkStatus();
}

#define EMBERT_RULE_KEY(rule, help)                                                              \
  OptionKey {                                                                                    \
#rule, true, 0, 1, help, [](PolicyOptions & o) -> bool* { return &o.rule.enabled; }, nullptr \
  }
#define EMBERT_BOOL_KEY(rule, field, help)                                                                \
  OptionKey {                                                                                             \
#rule "." #field, true, 0, 1, help, [](PolicyOptions & o) -> bool* { return &o.rule.field; }, nullptr \
  }
#define EMBERT_INT_KEY(rule, field, lo, hi, help)                                                           \
  OptionKey {                                                                                               \
#rule "." #field, false, lo, hi, help, nullptr, [](PolicyOptions & o) -> int* { return &o.rule.field; } \
  }

const OptionKey kKeys[] = {
    EMBERT_RULE_KEY(obstacle, "a failed navigation action becomes the likeliest other move"),
    EMBERT_RULE_KEY(interaction_recovery,
                    "a failed interaction is retried on the next-best object, then moves"),
    EMBERT_INT_KEY(interaction_recovery, max_other_objects, 0, InteractionRecoveryOptions::kMaxOtherObjects,
                   "other objects tried for one failed interaction"),
    EMBERT_BOOL_KEY(interaction_recovery, by_reason,
                    "move at once after a failure no other object can fix (hand, knife)"),
    EMBERT_BOOL_KEY(interaction_recovery, approach, "after a not_visible failure the move is MoveAhead"),
    EMBERT_RULE_KEY(receptacle, "a closed receptacle is opened, an open one is put into"),
    EMBERT_RULE_KEY(known_failure, "an action the session's outcomes show will fail is replaced"),
    EMBERT_RULE_KEY(loop_escape, "a move into a state arrived at too often becomes the least worn move"),
    EMBERT_INT_KEY(loop_escape, arrivals, 1, LoopEscapeOptions::kMaxArrivals,
                   "arrivals at one cell and heading that start an escape"),
    EMBERT_RULE_KEY(object_grounding, "an interaction keeps to an object of a class the texts name"),
    EMBERT_RULE_KEY(early_stop, "a Stop puts the held object where the goal says first"),
    EMBERT_INT_KEY(early_stop, max_stops, 1, EarlyStopOptions::kMaxStops,
                   "Stops revised per session, at most"),
    EMBERT_BOOL_KEY(early_stop, look_at,
                    "under a look-at goal a Stop picks the object up or lights the lamp"),
    EMBERT_BOOL_KEY(early_stop, movable, "a Stop carries a receptacle the goal puts somewhere else"),
    EMBERT_BOOL_KEY(early_stop, second_object,
                    "under a goal for two objects a Stop after one fetches another"),
    EMBERT_BOOL_KEY(early_stop, pick, "a Stop before anything was taken or put picks up what the goal names"),
    EMBERT_BOOL_KEY(early_stop, skip_source,
                    "a place the goal names after \"from\" is not one to put the object"),
    EMBERT_RULE_KEY(instruction_stall, "an instruction used too long with no interaction is given up"),
    EMBERT_INT_KEY(instruction_stall, steps, 1, InstructionStallOptions::kMaxSteps,
                   "steps without an interaction that give an instruction up"),
};

#undef EMBERT_RULE_KEY
#undef EMBERT_BOOL_KEY
#undef EMBERT_INT_KEY

constexpr std::array<std::string_view, 3> kPresets = {"embert", "guided", "network"};

}  // namespace

absl::Status InteractionRecoveryOptions::Validate() const {
  return CheckRange("interaction_recovery.max_other_objects", max_other_objects, 0, kMaxOtherObjects);
}
absl::Status LoopEscapeOptions::Validate() const {
  return CheckRange("loop_escape.arrivals", arrivals, 1, kMaxArrivals);
}
absl::Status EarlyStopOptions::Validate() const {
  return CheckRange("early_stop.max_stops", max_stops, 1, kMaxStops);
}
absl::Status InstructionStallOptions::Validate() const {
  return CheckRange("instruction_stall.steps", steps, 1, kMaxSteps);
}

absl::Status PolicyOptions::Validate() const {
  for (const absl::Status& s : {obstacle.Validate(), interaction_recovery.Validate(), receptacle.Validate(),
                                known_failure.Validate(), loop_escape.Validate(), object_grounding.Validate(),
                                early_stop.Validate(), instruction_stall.Validate()}) {
    if (!s.ok()) return s;
  }
  return absl::OkStatus();
}

std::span<const std::string_view> PresetNames() { return kPresets; }

absl::StatusOr<PolicyOptions> Preset(std::string_view name) {
  PolicyOptions o;
  o.preset = std::string(name);
  if (name == "embert") return o;  // the defaults are the paper's procedure
  if (name == "network") {
    o.obstacle.enabled = false;
    o.interaction_recovery.enabled = false;
    return o;
  }
  if (name == "guided") {
    // no retry on another object, the move at once: best of 0, 1, 2 on dev (docs/results.md)
    o.interaction_recovery.max_other_objects = 0;
    o.interaction_recovery.by_reason = true;
    o.interaction_recovery.approach = true;
    o.receptacle.enabled = true;
    o.known_failure.enabled = true;
    o.loop_escape.enabled = true;
    o.object_grounding.enabled = true;
    o.early_stop.enabled = true;
    // each of these, and approach above, added SR on dev measured one at a time (docs/results.md)
    o.early_stop.look_at = true;
    o.early_stop.movable = true;
    o.early_stop.second_object = true;
    o.early_stop.pick = true;
    o.early_stop.skip_source = true;
    o.instruction_stall.enabled = true;
    return o;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("policy '", std::string(name.substr(0, 64)), "' is not one of embert, guided, network"));
}

std::span<const OptionKey> OptionKeys() { return kKeys; }

absl::Status SetOption(PolicyOptions* options, std::string_view key, std::string_view value) {
  for (const OptionKey& k : OptionKeys()) {
    if (k.key != key) continue;
    if (k.boolean) {
      const bool on = value == "on" || value == "true";
      if (!on && value != "off" && value != "false") {
        return absl::InvalidArgumentError(absl::StrCat("policy option ", std::string(key), " = '",
                                                       std::string(value.substr(0, 64)),
                                                       "' is not on|off|true|false"));
      }
      *k.bool_field(*options) = on;
      return absl::OkStatus();
    }
    int v = 0;
    const auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), v);
    if (ec != std::errc() || end != value.data() + value.size() || value.empty()) {
      return absl::InvalidArgumentError(absl::StrCat("policy option ", std::string(key), " = '",
                                                     std::string(value.substr(0, 64)),
                                                     "' is not an integer in [", k.lo, ", ", k.hi, "]"));
    }
    if (absl::Status s = CheckRange(key, v, k.lo, k.hi); !s.ok()) return s;
    *k.int_field(*options) = v;
    return absl::OkStatus();
  }
  return absl::InvalidArgumentError(
      absl::StrCat("policy option '", std::string(key.substr(0, 64)),
                   "' is not a rule or rule option (docs/api.md, \"Policies\")"));
}

std::vector<std::pair<std::string, std::string>> OptionValues(const PolicyOptions& options) {
  PolicyOptions o = options;  // the table's accessors take a mutable struct
  std::vector<std::pair<std::string, std::string>> out;
  for (const OptionKey& k : OptionKeys()) {
    const bool rule = k.key.find('.') == std::string_view::npos;
    std::string v = k.boolean ? (*k.bool_field(o) ? (rule ? "on" : "true") : (rule ? "off" : "false"))
                              : absl::StrCat(*k.int_field(o));
    out.emplace_back(std::string(k.key), std::move(v));
  }
  return out;
}

absl::StatusOr<PolicyOptions> ResolveOptions(std::string_view preset,
                                             const std::map<std::string, std::string>& overrides) {
  absl::StatusOr<PolicyOptions> o = Preset(preset.empty() ? kDefaultPreset : preset);
  if (!o.ok()) return o.status();
  for (const auto& [key, value] : overrides) {
    if (absl::Status s = SetOption(&*o, key, value); !s.ok()) return s;
  }
  if (absl::Status s = o->Validate(); !s.ok()) return s;
  return o;
}

}  // namespace embert::policy
