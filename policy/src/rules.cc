#include "rules.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <optional>
#include <string>

namespace embert::policy::internal {
namespace {

using model::ObjectChoice;

const std::string& Name(const RuleContext& c, int action) {
  return c.config.actions[static_cast<size_t>(action)];
}

// The front-view choice of detection `index`, with its probability.
ObjectChoice FrontChoice(const RuleContext& c, int index) {
  return ObjectChoice{0, index, FrontObjectProb(c.config, c.out.object_logits, index)};
}

// Whether action `a` is a better replacement than `b`: the less worn first
// when `by_wear` (OutcomeMemory::Wear; a move into a known-blocked cell is worn
// most, a non-move more), then the likelier.
bool Better(const RuleContext& c, const OutcomeMemory& memory, bool by_wear, int a, int b) {
  const float yaw = c.observation.agent_yaw_deg;
  const auto worn = [&](int x) {
    return memory.WearAfter(Name(c, x), yaw).value_or(OutcomeMemory::Wear{true, INT32_MAX, INT32_MAX});
  };
  if (by_wear) {
    const OutcomeMemory::Wear wa = worn(a), wb = worn(b);
    if (wa != wb) return wa < wb;
  }
  return c.out.action_probs[static_cast<size_t>(a)] > c.out.action_probs[static_cast<size_t>(b)];
}

// The best action (Better) other than `chosen` that `allowed` admits and that
// the outcome memory does not know to fail; -1 when none.
template <typename Allowed>
int BestReplacement(const RuleContext& c, const OutcomeMemory& memory, int chosen, bool by_wear,
                    Allowed allowed) {
  int best = -1;
  for (int a = 0; a < c.config.num_actions(); ++a) {
    if (a == chosen || !allowed(a) ||
        !memory.KnownFailure(Name(c, a), c.observation.agent_yaw_deg, c.observation.camera_horizon_deg)
             .empty()) {
      continue;
    }
    if (best < 0 || Better(c, memory, by_wear, a, best)) best = a;
  }
  return best;
}

// The likeliest move other than `failed` by the stored probabilities (DESIGN §3); -1 when none.
int NextMove(const RuleContext& c, int failed) {
  int best = -1;
  for (int a = 0; a < c.config.num_actions(); ++a) {
    if (!c.kinds.move(a) || a == failed) continue;
    if (best < 0 ||
        c.out.action_probs[static_cast<size_t>(a)] > c.out.action_probs[static_cast<size_t>(best)]) {
      best = a;
    }
  }
  return best;
}

// The words of the session's goal and of its instruction `instruction`.
ClassWords::WordSet SessionWords(const PolicyState& s, int instruction) {
  ClassWords::WordSet named;
  ClassWords::AddTextWords(s.goal, &named);
  if (instruction >= 0 && instruction < static_cast<int>(s.instructions.size())) {
    ClassWords::AddTextWords(s.instructions[static_cast<size_t>(instruction)], &named);
  }
  return named;
}

// ---------------------------------------------------------------- recovery

// Whether the failed action of `s` is an interaction of `kinds`.
bool FailedInteraction(const model::ActionKinds& kinds, const PolicyState& s) {
  return s.last_action >= 0 && kinds.interaction(s.last_action);
}

class ReceptacleRule : public Rule {
 public:
  std::string_view name() const override { return "receptacle"; }
  bool Takes(const model::ModelConfig& c, const model::ActionKinds&, const PolicyState& s,
             const Outcome& o) const override {
    return Fix(c, s, o) >= 0;
  }
  // The agent has not moved, so the detection is the one the failed step chose.
  void Recover(const RuleContext& c, PolicyState& s, const Outcome& o, Decision& d) const override {
    const int action = Fix(c.config, s, o);
    std::fill(s.tried.begin(), s.tried.end(), 0);
    s.tried[static_cast<size_t>(s.last_object_index)] = 1;
    s.last_network.object = ObjectChoice{0, s.last_object_index, 0};
    Change(d, name(), action == c.config.ActionIndex("OpenObject") ? "open" : "put", action,
           FrontChoice(c, s.last_object_index));
  }

 private:
  // the action that does what the refusal asks for, or -1
  static int Fix(const model::ModelConfig& c, const PolicyState& s, const Outcome& o) {
    if (s.last_action < 0 || s.last_object_index < 0 || s.last_object_index >= s.last_front_count) return -1;
    const std::string& failed = c.actions[static_cast<size_t>(s.last_action)];
    if (failed == "PutObject" && o.reason == FailureReason::kReceptacleClosed) {
      return c.ActionIndex("OpenObject");
    }
    if (failed == "OpenObject" && o.reason == FailureReason::kAlreadyOpen && s.memory.holding() == true) {
      return c.ActionIndex("PutObject");
    }
    return -1;
  }
};

class InteractionRecoveryRule : public Rule {
 public:
  explicit InteractionRecoveryRule(const InteractionRecoveryOptions& o) : o_(o) {}
  std::string_view name() const override { return "interaction_recovery"; }
  bool Takes(const model::ModelConfig&, const model::ActionKinds& kinds, const PolicyState& s,
             const Outcome&) const override {
    return FailedInteraction(kinds, s);
  }
  void Recover(const RuleContext& c, PolicyState& s, const Outcome& o, Decision& d) const override {
    const ObjectChoice acted = s.last_network.object;
    // other objects tried so far for this failed step (the step's own choice is marked too)
    const int others = static_cast<int>(std::count(s.tried.begin(), s.tried.end(), 1)) -
                       (acted.view == 0 && acted.index >= 0 ? 1 : 0);
    const bool try_objects = !o_.by_reason || FailureDependsOnObject(o.reason);
    if (try_objects && others < o_.max_other_objects) {
      int best = -1;
      for (int i = 0; i < s.last_front_count; ++i) {
        const bool allowed = c.retry_allowed.empty() || c.retry_allowed[static_cast<size_t>(i)] != 0;
        if (allowed && !s.tried[static_cast<size_t>(i)] &&
            (best < 0 ||
             c.out.object_logits[static_cast<size_t>(i)] > c.out.object_logits[static_cast<size_t>(best)])) {
          best = i;
        }
      }
      if (best >= 0) {
        s.tried[static_cast<size_t>(best)] = 1;
        Change(d, name(), "other_object", d.action, FrontChoice(c, best));
        return;
      }
    }
    if (o_.approach && o.reason == FailureReason::kNotVisible) {
      const int ahead = c.config.ActionIndex("MoveAhead");
      if (ahead >= 0 &&
          s.memory.KnownFailure("MoveAhead", c.observation.agent_yaw_deg, c.observation.camera_horizon_deg)
              .empty()) {
        Change(d, name(), "approach", ahead, d.object);
        return;
      }
    }
    const int move = NextMove(c, d.action);
    if (move >= 0) Change(d, name(), "move", move, d.object);
  }

 private:
  InteractionRecoveryOptions o_;
};

class ObstacleRule : public Rule {
 public:
  std::string_view name() const override { return "obstacle"; }
  // a failed Stop (the episode is over) moves too
  bool Takes(const model::ModelConfig&, const model::ActionKinds& kinds, const PolicyState& s,
             const Outcome&) const override {
    return s.last_action >= 0 && !kinds.interaction(s.last_action);
  }
  void Recover(const RuleContext& c, PolicyState&, const Outcome&, Decision& d) const override {
    const int move = NextMove(c, d.action);
    if (move >= 0) Change(d, name(), "next_move", move, d.object);
  }
};

// ---------------------------------------------------------------- revision

// An action the outcome memory knows will fail is replaced: a navigation
// action by another of the moves, an interaction by the likeliest other
// action, in both cases among those not known to fail. A MoveAhead into a
// known blocked cell becomes the less worn turn (the likelier when they tie),
// a refused look the likeliest move. Nothing changes when every way is known
// to fail.
class KnownFailureRule : public Rule {
 public:
  std::string_view name() const override { return "known_failure"; }
  void Revise(const RuleContext& c, PolicyState& s, Decision& d) const override {
    const std::string_view why = s.memory.KnownFailure(Name(c, d.action), c.observation.agent_yaw_deg,
                                                       c.observation.camera_horizon_deg);
    if (why.empty()) return;
    const bool navigation = c.kinds.navigation(d.action);
    const bool by_wear = Name(c, d.action) == "MoveAhead";
    const int best = BestReplacement(c, s.memory, d.action, by_wear,
                                     [&](int a) { return !navigation || c.kinds.move(a); });
    if (best >= 0) Change(d, name(), why, best, d.object);
  }
};

// A move chosen where the agent has arrived `arrivals` times (one cell and
// heading) becomes the least worn move, the likeliest among those that tie,
// unless the choice already leads where the escape would.
class LoopEscapeRule : public Rule {
 public:
  explicit LoopEscapeRule(const LoopEscapeOptions& o) : o_(o) {}
  std::string_view name() const override { return "loop_escape"; }
  void Revise(const RuleContext& c, PolicyState& s, Decision& d) const override {
    if (!c.kinds.move(d.action) || s.memory.ArrivalsHere(c.observation.agent_yaw_deg) < o_.arrivals) return;
    const int best = BestReplacement(c, s.memory, d.action, true, [&](int a) { return c.kinds.move(a); });
    if (best >= 0 && Better(c, s.memory, true, best, d.action)) {
      Change(d, name(), "least_worn", best, d.object);
    }
  }

 private:
  LoopEscapeOptions o_;
};

// Changes the step to `action` on the likeliest front-view detection that
// `named` admits, as `front_detail`; with none in front, to the turn toward
// the likeliest one in another view, the less worn turn for the back view
// ("turn_to_object"); with none in view, to the least worn move ("search").
// Nothing changes when every way is known to fail.
template <typename Named>
void GroundTo(const RuleContext& c, const PolicyState& s, std::string_view rule, int action, Named named,
              std::string_view front_detail, Decision& d) {
  const model::StepOutput& o = c.out;
  std::array<int, model::kNumViews> best{-1, -1, -1, -1};  // the likeliest named detection in each view
  for (int v = 0, slot = 0; v < model::kNumViews;
       slot += c.config.objects_per_view[static_cast<size_t>(v)], ++v) {
    for (int i = slot; i < slot + c.config.objects_per_view[static_cast<size_t>(v)]; ++i) {
      int& b = best[static_cast<size_t>(v)];
      if (named(i) &&
          (b < 0 || o.object_logits[static_cast<size_t>(i)] > o.object_logits[static_cast<size_t>(b)])) {
        b = i;
      }
    }
  }
  if (best[0] >= 0) {
    Change(d, rule, front_detail, action, FrontChoice(c, best[0]));
    return;
  }
  int view = -1;
  for (int v = 1; v < model::kNumViews; ++v) {
    const int b = best[static_cast<size_t>(v)];
    if (b >= 0 && (view < 0 || o.object_logits[static_cast<size_t>(b)] >
                                   o.object_logits[static_cast<size_t>(best[static_cast<size_t>(view)])])) {
      view = v;
    }
  }
  // views go clockwise: right, back, left
  const int move = BestReplacement(c, s.memory, d.action, true, [&](int a) {
    const std::string& n = Name(c, a);
    if (view == 1) return n == "RotateRight";
    if (view == 3) return n == "RotateLeft";
    if (view == 2) return n == "RotateRight" || n == "RotateLeft";
    return c.kinds.move(a);
  });
  if (move >= 0) Change(d, rule, view > 0 ? "turn_to_object" : "search", move, d.object);
}

// An interaction the network chose on an object whose tag class neither the
// goal nor the present instruction names (ClassWords), when they name some
// class the interaction targets, goes to the likeliest named front
// detection ("other_object"), or toward one (GroundTo). A failed
// interaction's retries keep to named objects.
class ObjectGroundingRule : public Rule {
 public:
  std::string_view name() const override { return "object_grounding"; }
  void Revise(const RuleContext& c, PolicyState& s, Decision& d) const override {
    if (!d.network || c.out.object_tags.empty() || !c.kinds.interaction(d.action)) return;
    const std::string& chosen = Name(c, d.action);
    if (!c.words.has_targets(chosen)) return;
    const ClassWords::WordSet named = SessionWords(s, d.instruction_index);
    if (!c.words.NamesAny(chosen, named)) return;  // nothing to ground it in
    const auto is_named = [&](int slot) {
      return c.words.Names(chosen, c.out.object_tags[static_cast<size_t>(slot)], named);
    };
    if (d.object.view == 0 && d.object.index >= 0 && is_named(d.object.index)) return;
    GroundTo(c, s, name(), d.action, is_named, "other_object", d);
  }
  bool LimitRetries(const RuleContext& c, const PolicyState& s,
                    std::vector<uint8_t>* allowed) const override {
    if (s.last_action < 0 || s.last_network.object_tags.empty() || !c.kinds.interaction(s.last_action)) {
      return false;
    }
    const std::string& failed = Name(c, s.last_action);
    if (!c.words.has_targets(failed)) return false;
    const ClassWords::WordSet named = SessionWords(s, s.instruction);
    if (!c.words.NamesAny(failed, named)) return false;
    allowed->assign(static_cast<size_t>(c.config.objects_per_view[0]), 0);
    for (int i = 0; i < c.config.objects_per_view[0]; ++i) {
      (*allowed)[static_cast<size_t>(i)] =
          c.words.Names(failed, s.last_network.object_tags[static_cast<size_t>(i)], named);
    }
    return true;
  }
};

// ALFRED's goals end with the object put down where the goal says, but for
// looking at it under a lamp. A Stop under a goal that names a class
// PutObject targets, other than the object's own, and no class that
// ToggleObjectOn targets and PutObject does not (a lamp: a look-at goal), is
// early (OutcomeMemory::Hand):
//   - with an object in hand, it becomes a PutObject on a named class
//     ("put_before_stop");
//   - with the hand empty since the last put went into a class the goal does
//     not name (a fridge, on the way to the table), it takes the object back:
//     OpenObject on that receptacle when the agent closed it after, else
//     PickupObject on the object's class ("undo_put");
//   - with `movable`, and the hand empty since the last put went into a named
//     class that can be carried (PickupObject targets it: a mug) while the
//     goal names another class to put things in (the table), it picks that
//     receptacle up ("carry_receptacle"), unless the put before it had put
//     the receptacle there already. The next Stop puts it down.
//   - with `second_object`, under a goal that asks for two ("two", "both",
//     "pair"), and the hand empty since the last put went where the goal says
//     while the put before it was not the same, it picks up another object of
//     that class ("fetch_second"); standing where it put the first one down,
//     facing the same way, it only turns toward one in another view or
//     searches. The next Stop puts it down where the goal says.
// With `pick`, a Stop with the hand empty and nothing put this session picks
// up an object of a class the goal names ("pick_before_stop"), not one it
// names to put things in when it names another. With `skip_source`, the
// classes of the goal's "from" phrase (ClassWords::AddDestinationWords) are
// not named here.
// With `look_at`, a Stop under a look-at goal is early with the hand empty
// (PickupObject on a named class, "pick_before_stop") and with something in
// hand while nothing has been lit this session (ToggleObjectOn on a named
// class, "light_before_stop").
// Each goes to the likeliest such front detection, or toward one (GroundTo),
// max_stops times at most in a session.
class EarlyStopRule : public Rule {
 public:
  explicit EarlyStopRule(const EarlyStopOptions& o) : o_(o) {}
  std::string_view name() const override { return "early_stop"; }
  void Revise(const RuleContext& c, PolicyState& s, Decision& d) const override {
    if (!d.network || c.out.object_tags.empty() || !c.kinds.stop(d.action)) return;
    if (s.stops_grounded >= o_.max_stops || !s.memory.holding().has_value()) return;
    ClassWords::WordSet goal;
    ClassWords::AddTextWords(s.goal, &goal);
    const bool look_at = c.words.NamesAnyNotTargetOf(kToggle, kPut, goal);
    if (!look_at && o_.skip_source) {
      goal.clear();
      ClassWords::AddDestinationWords(s.goal, &goal);
    }
    const Fix fix = look_at ? LookAtFix(s) : PutFix(c, s, goal);
    const int action = fix.action.empty() ? -1 : c.config.ActionIndex(fix.action);
    if (action < 0) return;
    ++s.stops_grounded;
    const auto named = [&](int slot) {
      if (fix.not_in_front && slot < c.config.objects_per_view[0]) return false;
      const int k = c.out.object_tags[static_cast<size_t>(slot)];
      if (fix.not_put_target && c.words.Names(kPut, k, goal)) return false;
      return fix.by_class ? k == fix.tag : k != fix.tag && c.words.Names(fix.action, k, goal);
    };
    GroundTo(c, s, name(), action, named, fix.detail, d);
  }

 private:
  static inline const std::string kPut = "PutObject", kPickup = "PickupObject", kToggle = "ToggleObjectOn";

  // What an early Stop does instead: `action` on a detection of class `tag`
  // when `by_class`, else on one of a class other than `tag` that the goal
  // names as a target of `action`. No action: the Stop stands.
  struct Fix {
    std::string action;
    bool by_class = false;
    int tag = -1;
    std::string_view detail;
    bool not_in_front = false;    // only toward one in another view
    bool not_put_target = false;  // nor of a class the goal names to put things in
  };

  static bool AsksForTwo(const ClassWords::WordSet& goal) {
    return goal.contains("two") || goal.contains("both") || goal.contains("pair");
  }

  Fix PutFix(const RuleContext& c, const PolicyState& s, const ClassWords::WordSet& goal) const {
    const OutcomeMemory::Hand& hand = s.memory.hand();
    const bool holding = *s.memory.holding();
    const int object = holding ? hand.held : hand.put;
    const bool undo = !holding && hand.put >= 0 && hand.put_into >= 0;
    if (!c.words.NamesAny(kPut, goal, object)) return {};
    if (!holding && !undo) {
      // nothing in hand and nothing put: the object first, not what it goes into when the goal names both
      if (!o_.pick || s.memory.puts()[0] != OutcomeMemory::Put{}) return {};
      return {
          kPickup, false, -1, "pick_before_stop", false, c.words.NamesAnyNotTargetOf(kPickup, kPut, goal)};
    }
    if (holding) return {kPut, false, object, "put_before_stop"};
    if (!c.words.Names(kPut, hand.put_into, goal)) {
      return hand.put_into_closed ? Fix{"OpenObject", true, hand.put_into, "undo_put"}
                                  : Fix{kPickup, true, hand.put, "undo_put"};
    }
    // it went where the goal says; one of two?
    const OutcomeMemory::Put& last = s.memory.puts()[0];
    if (o_.second_object && last.object >= 0 && last != s.memory.puts()[1] && AsksForTwo(goal)) {
      // not the one just put down, in front of the agent where it put it
      return {kPickup, true, last.object, "fetch_second", s.memory.AtLastPut(c.observation.agent_yaw_deg)};
    }
    // into a receptacle to carry on?
    const int carried = hand.put_into;
    if (!o_.movable || !c.words.Names(kPickup, carried, goal) || !c.words.NamesAny(kPut, goal, carried)) {
      return {};
    }
    const OutcomeMemory::Put& before = s.memory.puts()[1];
    const bool carried_there =
        before.object == carried && before.into != carried && c.words.Names(kPut, before.into, goal);
    if (carried_there) return {};
    return {kPickup, true, carried, "carry_receptacle"};
  }

  Fix LookAtFix(const PolicyState& s) const {
    if (!o_.look_at) return {};
    if (!*s.memory.holding()) return {kPickup, false, -1, "pick_before_stop"};
    if (!s.memory.lit()) return {kToggle, false, -1, "light_before_stop"};
    return {};
  }

  EarlyStopOptions o_;
};

// A step instruction the session has used for `steps` steps with no
// interaction chosen is given up: the agent is lost, and the next instruction
// may name what it can find. The session moves on to it, but never past the
// last step instruction to "stop.".
class InstructionStallRule : public Rule {
 public:
  explicit InstructionStallRule(const InstructionStallOptions& o) : o_(o) {}
  std::string_view name() const override { return "instruction_stall"; }
  void Revise(const RuleContext& c, PolicyState& s, Decision& d) const override {
    const int at = d.instruction_index;
    if (at != s.instruction_at) {
      s.instruction_at = at;
      s.instruction_steps = 0;
      s.instruction_interacted = false;
    }
    ++s.instruction_steps;
    if (c.kinds.interaction(d.action)) s.instruction_interacted = true;
    if (d.advanced() || s.instruction_interacted || s.instruction_steps < o_.steps ||
        at + 2 >= static_cast<int>(s.instructions.size())) {
      return;
    }
    d.next_instruction = at + 1;
    d.revisions.push_back(Revision{name(), "stalled", d.action, d.object});
  }

 private:
  InstructionStallOptions o_;
};

}  // namespace

void Change(Decision& d, std::string_view rule, std::string_view detail, int action,
            model::ObjectChoice object) {
  d.revisions.push_back(Revision{rule, detail, d.action, d.object});
  d.action = action;
  d.object = object;
}

std::vector<std::unique_ptr<Rule>> MakeRules(const PolicyOptions& o) {
  std::vector<std::unique_ptr<Rule>> rules;
  if (o.receptacle.enabled) rules.push_back(std::make_unique<ReceptacleRule>());
  if (o.interaction_recovery.enabled) {
    rules.push_back(std::make_unique<InteractionRecoveryRule>(o.interaction_recovery));
  }
  if (o.obstacle.enabled) rules.push_back(std::make_unique<ObstacleRule>());
  if (o.known_failure.enabled) rules.push_back(std::make_unique<KnownFailureRule>());
  if (o.loop_escape.enabled) rules.push_back(std::make_unique<LoopEscapeRule>(o.loop_escape));
  if (o.object_grounding.enabled) rules.push_back(std::make_unique<ObjectGroundingRule>());
  if (o.early_stop.enabled) rules.push_back(std::make_unique<EarlyStopRule>(o.early_stop));
  if (o.instruction_stall.enabled) {
    rules.push_back(std::make_unique<InstructionStallRule>(o.instruction_stall));
  }
  return rules;
}

}  // namespace embert::policy::internal
