// The policy's options: which rules run, each rule's settings, the presets,
// and one table of keys ("RULE", "RULE.OPTION") that drives parsing,
// validation, the dump and the docs. docs/api.md "Policies" describes each rule.
#ifndef EMBERT_POLICY_OPTIONS_H_
#define EMBERT_POLICY_OPTIONS_H_

#include <map>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace embert::policy {

// "obstacle" (DESIGN §3, from MOCA): a failed navigation action becomes the
// likeliest other of MoveAhead, RotateLeft and RotateRight.
struct ObstacleOptions {
  bool enabled = true;
  absl::Status Validate() const { return absl::OkStatus(); }
};

// "interaction_recovery" (DESIGN §3, the released code): a failed interaction
// is retried on the next-best front-view object not yet tried, then the rule
// moves (the obstacle rule's choice). The default tries every front-view
// object, as DESIGN §3 has it.
struct InteractionRecoveryOptions {
  static constexpr int kMaxOtherObjects = 1024;
  bool enabled = true;
  int max_other_objects = kMaxOtherObjects;  // other objects tried for one failed step, [0, 1024]
  // true: after a failure no other object can fix (FailureDependsOnObject:
  // an empty or full hand, no knife) the rule moves at once
  bool by_reason = false;
  // true: after a `not_visible` failure (the object is too far) the move is
  // MoveAhead, toward it, unless the outcome memory knows it blocked
  bool approach = false;
  absl::Status Validate() const;
};

// "receptacle": a PutObject refused as receptacle_closed becomes OpenObject
// on the same detection; an OpenObject refused as already_open, with an
// object in hand, becomes PutObject on it. Runs before the recovery.
struct ReceptacleOptions {
  bool enabled = false;
  absl::Status Validate() const { return absl::OkStatus(); }
};

// "known_failure": an action the outcome memory knows will fail (a MoveAhead
// into a refused cell, a PutObject with an empty hand, ...) is replaced.
struct KnownFailureOptions {
  bool enabled = false;
  absl::Status Validate() const { return absl::OkStatus(); }
};

// "loop_escape": a move chosen where the agent has arrived `arrivals` times
// (the same cell and heading) becomes the least worn move.
struct LoopEscapeOptions {
  static constexpr int kMaxArrivals = 1000;
  bool enabled = false;
  int arrivals = 4;  // [1, 1000]
  absl::Status Validate() const;
};

// "object_grounding": an interaction on an object of a class neither the goal
// nor the present instruction names, when they name a class that interaction
// targets, goes to a named front detection, or turns or searches toward one;
// a failed interaction's retries keep to named objects. Needs a model folder
// that names its tag classes.
struct ObjectGroundingOptions {
  bool enabled = false;
  absl::Status Validate() const { return absl::OkStatus(); }
};

// "early_stop": a Stop under a goal that asks for an object put somewhere
// puts the held object there first, or takes it back from a receptacle the
// goal does not name; at most `max_stops` Stops a session.
struct EarlyStopOptions {
  static constexpr int kMaxStops = 1000;
  bool enabled = false;
  int max_stops = 30;  // [1, 1000]
  // under a goal to look at an object by a lamp: a Stop with the hand empty
  // picks the object up, one with the object in hand and nothing lit turns
  // the lamp on
  bool look_at = false;
  // a Stop after the object went into a receptacle the goal names that can be
  // carried (a mug), when the goal names another to put it in, picks the
  // receptacle up
  bool movable = false;
  // under a goal that asks for two objects ("two", "both", "pair"), a Stop
  // after one was put where the goal says fetches another of its class
  bool second_object = false;
  // a Stop under a goal to put an object somewhere, with the hand empty and
  // nothing put yet, picks up an object the goal names
  bool pick = false;
  // the goal's "from" phrase names where the object comes from, not where it goes
  bool skip_source = false;
  absl::Status Validate() const;
};

// "instruction_stall": a step instruction used `steps` steps with no
// interaction chosen is given up for the next one (never for "stop.").
struct InstructionStallOptions {
  static constexpr int kMaxSteps = 1000;
  bool enabled = false;
  int steps = 40;  // [1, 1000]
  absl::Status Validate() const;
};

struct PolicyOptions {
  std::string preset;  // the preset these options started from
  ObstacleOptions obstacle;
  InteractionRecoveryOptions interaction_recovery;
  ReceptacleOptions receptacle;
  KnownFailureOptions known_failure;
  LoopEscapeOptions loop_escape;
  ObjectGroundingOptions object_grounding;
  EarlyStopOptions early_stop;
  InstructionStallOptions instruction_stall;

  // Each rule's Validate(); the error names the key, the value and the limit.
  absl::Status Validate() const;
};

// The preset names, default first.
std::span<const std::string_view> PresetNames();
inline constexpr std::string_view kDefaultPreset = "embert";

// The options of preset `name`; INVALID_ARGUMENT naming the presets otherwise.
absl::StatusOr<PolicyOptions> Preset(std::string_view name);

// One key of the option table: "RULE" (whether the rule runs) or "RULE.OPTION".
struct OptionKey {
  std::string_view key;
  bool boolean;  // true: on/off (true/false); false: an integer in [lo, hi]
  int lo, hi;
  std::string_view help;
  bool* (*bool_field)(PolicyOptions&);
  int* (*int_field)(PolicyOptions&);
};
std::span<const OptionKey> OptionKeys();

// Sets `key` to `value` ("on"/"off"/"true"/"false" for a rule or a boolean, a
// decimal integer otherwise). INVALID_ARGUMENT naming the key, the value and
// the limit when the key is unknown or the value does not fit.
absl::Status SetOption(PolicyOptions* options, std::string_view key, std::string_view value);

// Every key with its value as SetOption reads it ("on", "off", "40"), in table order.
std::vector<std::pair<std::string, std::string>> OptionValues(const PolicyOptions& options);

// Preset `preset` (empty: kDefaultPreset) with `overrides` applied in key order.
absl::StatusOr<PolicyOptions> ResolveOptions(std::string_view preset,
                                             const std::map<std::string, std::string>& overrides);

}  // namespace embert::policy

#endif  // EMBERT_POLICY_OPTIONS_H_
