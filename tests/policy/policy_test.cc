// The policy's rules, one by one and in presets, on hand-made network outputs
// and outcomes: no model, no process. Each rule's test enables that rule alone
// (the "network" preset plus the rule) and checks the action it gives, so that
// it fails when the rule does not run.
#include "embert/policy/policy.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "embert/model/config.h"
#include "embert/model/model.h"
#include "embert/policy/failure.h"
#include "embert/policy/options.h"

namespace embert::policy {
namespace {

using ::testing::HasSubstr;

// the test config's tag classes, in tag order
constexpr int kApple = 0, kSink = 1, kFridge = 2, kLamp = 3, kMug = 4;
constexpr float kPad = -std::numeric_limits<float>::infinity();

// One detection of a made-up panorama: its tag class and the network's object logit.
struct Det {
  int tag;
  float logit;
};
// The detections of each view: front, right, back, left.
using Scene = std::array<std::vector<Det>, model::kNumViews>;

model::ModelConfig TestConfig() {
  model::ModelConfig c;
  c.hidden_size = 8;
  c.actions = model::ModelConfig::AlfredActions();
  c.objects_per_view = {4, 2, 2, 2};
  c.object_tags = 5;
  c.object_tag_classes = {"Apple", "Sink", "Fridge", "DeskLamp", "Mug"};
  c.object_tag_targets = {{"PickupObject", {"Apple", "Mug"}},
                          {"PutObject", {"Sink", "Fridge", "Mug"}},
                          {"OpenObject", {"Fridge"}},
                          {"ToggleObjectOn", {"DeskLamp"}}};
  return c;
}

// A front view of one detection of each class, the apple likeliest.
Scene FrontOfEach() {
  return Scene{{{{kApple, 2.0f}, {kSink, 1.0f}, {kFridge, 0.5f}, {kLamp, -0.5f}}, {}, {}, {}}};
}

Outcome First() { return Outcome{}; }  // nothing reported: the session's first step
Outcome Succeeded(int action = -1) { return Outcome{true, true, action, FailureReason::kNone}; }
Outcome Failed(FailureReason reason, int action = -1) { return Outcome{true, false, action, reason}; }

Observation At(float yaw_deg, int front = 4, float horizon_deg = 30) {
  return Observation{yaw_deg, horizon_deg, front};
}

void ExpectRevision(const Decision& d, size_t i, std::string_view rule, std::string_view detail, int action,
                    int object_index) {
  ASSERT_LT(i, d.revisions.size()) << "no revision " << i;
  const Revision& r = d.revisions[i];
  EXPECT_EQ(r.rule, rule);
  EXPECT_EQ(r.detail, detail);
  EXPECT_EQ(r.action, action) << "the action before " << rule;
  EXPECT_EQ(r.object.index, object_index) << "the object before " << rule;
  if (object_index >= 0) {
    EXPECT_EQ(r.object.view, 0);
  }
}

void ExpectSameDecision(const Decision& a, const Decision& b) {
  EXPECT_EQ(a.step, b.step);
  EXPECT_EQ(a.network, b.network);
  EXPECT_EQ(a.action, b.action);
  EXPECT_EQ(a.object.view, b.object.view);
  EXPECT_EQ(a.object.index, b.object.index);
  EXPECT_EQ(a.object.prob, b.object.prob);
  EXPECT_EQ(a.instruction_index, b.instruction_index);
  EXPECT_EQ(a.next_instruction, b.next_instruction);
  ASSERT_EQ(a.revisions.size(), b.revisions.size());
  for (size_t i = 0; i < a.revisions.size(); ++i) {
    EXPECT_EQ(a.revisions[i].rule, b.revisions[i].rule) << i;
    EXPECT_EQ(a.revisions[i].detail, b.revisions[i].detail) << i;
    EXPECT_EQ(a.revisions[i].action, b.revisions[i].action) << i;
    EXPECT_EQ(a.revisions[i].object.view, b.revisions[i].object.view) << i;
    EXPECT_EQ(a.revisions[i].object.index, b.revisions[i].object.index) << i;
    EXPECT_EQ(a.revisions[i].object.prob, b.revisions[i].object.prob) << i;
  }
}

void ExpectSameState(const PolicyState& a, const PolicyState& b) {
  EXPECT_EQ(a.goal, b.goal);
  EXPECT_EQ(a.instructions, b.instructions);
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.instruction, b.instruction);
  EXPECT_EQ(a.last_action, b.last_action);
  EXPECT_EQ(a.last_yaw_deg, b.last_yaw_deg);
  EXPECT_EQ(a.last_horizon_deg, b.last_horizon_deg);
  EXPECT_EQ(a.last_object_index, b.last_object_index);
  EXPECT_EQ(a.last_object_tag, b.last_object_tag);
  const model::StepOutput &x = a.last_network, &y = b.last_network;
  EXPECT_EQ(x.step, y.step);
  EXPECT_EQ(x.action, y.action);
  EXPECT_EQ(x.action_logits, y.action_logits);
  EXPECT_EQ(x.action_probs, y.action_probs);
  EXPECT_EQ(x.object.view, y.object.view);
  EXPECT_EQ(x.object.index, y.object.index);
  EXPECT_EQ(x.object.prob, y.object.prob);
  EXPECT_EQ(x.object_logits, y.object_logits);
  EXPECT_EQ(x.receptacle_logits, y.receptacle_logits);
  EXPECT_EQ(x.object_tags, y.object_tags);
  EXPECT_EQ(x.next_instruction_prob, y.next_instruction_prob);
  EXPECT_EQ(x.instruction_index, y.instruction_index);
  EXPECT_EQ(x.advanced, y.advanced);
  EXPECT_EQ(x.state, y.state);
  EXPECT_EQ(a.last_front_count, b.last_front_count);
  EXPECT_EQ(a.tried, b.tried);
  EXPECT_EQ(a.memory.Serialize(), b.memory.Serialize());
  EXPECT_EQ(a.memory.holding(), b.memory.holding());
  EXPECT_EQ(a.stops_grounded, b.stops_grounded);
  EXPECT_EQ(a.instruction_at, b.instruction_at);
  EXPECT_EQ(a.instruction_steps, b.instruction_steps);
  EXPECT_EQ(a.instruction_interacted, b.instruction_interacted);
  EXPECT_EQ(a.Serialize(), b.Serialize());
}

class PolicyTest : public ::testing::Test {
 protected:
  PolicyTest() : config_(TestConfig()) {}

  int A(std::string_view name) const {
    const int a = config_.ActionIndex(name);
    EXPECT_GE(a, 0) << name;
    return a;
  }
  const std::string& Name(int action) const { return config_.actions[static_cast<size_t>(action)]; }

  // Preset `preset` with `options` set on it.
  std::unique_ptr<StepPolicy> Policy(const std::vector<std::pair<std::string, std::string>>& options,
                                     std::string_view preset = "network") const {
    absl::StatusOr<PolicyOptions> o = Preset(preset);
    EXPECT_TRUE(o.ok()) << o.status();
    for (const auto& [key, value] : options) {
      absl::Status s = SetOption(&*o, key, value);
      EXPECT_TRUE(s.ok()) << s;
    }
    absl::StatusOr<std::unique_ptr<StepPolicy>> p = StepPolicy::Create(config_, *o);
    EXPECT_TRUE(p.ok()) << p.status();
    return p.ok() ? std::move(*p) : nullptr;
  }

  // The network's output for one step of `scene`: `action` with probability
  // 0.5, the actions in `probs` with theirs, and each other action a small one
  // (the smaller the later it comes in the config); `object` its front-view
  // detection (-1: none).
  model::StepOutput Net(std::string_view action, const Scene& scene, int object = -1,
                        const std::map<std::string, float>& probs = {}) const {
    model::StepOutput o;
    o.action = A(action);
    for (int a = 0; a < config_.num_actions(); ++a) {
      auto it = probs.find(Name(a));
      const float p = a == o.action       ? 0.5f
                      : it != probs.end() ? it->second
                                          : 0.02f - 0.001f * static_cast<float>(a);
      o.action_probs.push_back(p);
      o.action_logits.push_back(std::log(p));
    }
    for (int v = 0; v < model::kNumViews; ++v) {
      const size_t n = static_cast<size_t>(config_.objects_per_view[static_cast<size_t>(v)]);
      EXPECT_LE(scene[static_cast<size_t>(v)].size(), n);
      for (size_t i = 0; i < n; ++i) {
        const bool real = i < scene[static_cast<size_t>(v)].size();
        o.object_logits.push_back(real ? scene[static_cast<size_t>(v)][i].logit : kPad);
        o.object_tags.push_back(real ? scene[static_cast<size_t>(v)][i].tag : -1);
      }
    }
    if (object >= 0) {
      o.object = model::ObjectChoice{0, object, FrontObjectProb(config_, o.object_logits, object)};
    }
    o.state.assign(static_cast<size_t>(config_.hidden_size), 0.25f);
    return o;
  }

  // One step: NeedsNetwork, then Decide with `net` when the network is needed
  // (the model session uses the instruction the policy told it). needed_
  // says whether it was.
  Decision Run(const StepPolicy& p, PolicyState& s, const Outcome& outcome, model::StepOutput net,
               const Observation& obs) {
    Decision d;
    absl::StatusOr<bool> needs = p.NeedsNetwork(s, outcome);
    EXPECT_TRUE(needs.ok()) << needs.status();
    if (!needs.ok()) return d;
    needed_ = *needs;
    net.instruction_index = s.instruction;
    absl::Status st = p.Decide(s, outcome, obs, needed_ ? &net : nullptr, &d);
    EXPECT_TRUE(st.ok()) << st;
    return d;
  }

  // A session of `p` that has taken one network step, `net` facing yaw 0.
  PolicyState Started(const StepPolicy& p, const model::StepOutput& net, const std::string& goal = "Do it.",
                      const Observation& obs = At(0)) {
    PolicyState s = p.NewState(goal, {"Do the first thing.", "Do the second thing.", "stop."});
    const Decision d = Run(p, s, First(), net, obs);
    EXPECT_TRUE(needed_);
    EXPECT_EQ(d.action, net.action);
    EXPECT_TRUE(d.revisions.empty());
    return s;
  }

  model::ModelConfig config_;
  bool needed_ = true;
};

// ---------------------------------------------------------------- obstacle

TEST_F(PolicyTest, ObstacleTurnsAFailedMoveIntoTheLikeliestOtherMove) {
  auto p = Policy({{"obstacle", "on"}});
  // LookDown is likelier than either turn, but not a move
  const model::StepOutput net =
      Net("MoveAhead", FrontOfEach(), -1, {{"RotateLeft", 0.1f}, {"RotateRight", 0.3f}, {"LookDown", 0.35f}});
  PolicyState s = Started(*p, net);
  EXPECT_EQ(s.last_action, A("MoveAhead"));

  const Outcome blocked = Failed(FailureReason::kBlocked);
  absl::StatusOr<bool> needs = p->NeedsNetwork(s, blocked);
  ASSERT_TRUE(needs.ok()) << needs.status();
  EXPECT_FALSE(*needs);
  Decision d = Run(*p, s, blocked, net, At(0));
  EXPECT_FALSE(needed_);
  EXPECT_FALSE(d.network);
  EXPECT_EQ(d.step, 1);
  EXPECT_EQ(Name(d.action), "RotateRight");
  ASSERT_EQ(d.revisions.size(), 1u);
  ExpectRevision(d, 0, "obstacle", "next_move", A("MoveAhead"), -1);
  EXPECT_TRUE(d.revised_by("obstacle"));
  EXPECT_FALSE(d.revised_by("interaction_recovery"));
  EXPECT_EQ(d.instruction_index, 0);
  EXPECT_EQ(d.next_instruction, 0);

  // the turn fails too: the likeliest of the other two, MoveAhead again
  d = Run(*p, s, Failed(FailureReason::kNone), net, At(0));
  EXPECT_FALSE(needed_);
  EXPECT_EQ(Name(d.action), "MoveAhead");
  ExpectRevision(d, 0, "obstacle", "next_move", A("RotateRight"), -1);
  EXPECT_EQ(d.step, 2);
  EXPECT_EQ(s.steps, 3);
}

TEST_F(PolicyTest, ObstacleTakesFailedLooksAndStopsButNotInteractions) {
  auto p = Policy({{"obstacle", "on"}});
  PolicyState look = Started(*p, Net("LookDown", FrontOfEach(), -1, {{"RotateLeft", 0.3f}}));
  Decision d = Run(*p, look, Failed(FailureReason::kHorizonLimit), model::StepOutput{}, At(0));
  EXPECT_FALSE(needed_);
  EXPECT_EQ(Name(d.action), "RotateLeft");
  ExpectRevision(d, 0, "obstacle", "next_move", A("LookDown"), -1);

  PolicyState stop =
      Started(*p, Net("Stop", FrontOfEach(), -1, {{"MoveAhead", 0.01f}, {"RotateRight", 0.2f}}));
  d = Run(*p, stop, Failed(FailureReason::kEpisodeOver), model::StepOutput{}, At(0));
  EXPECT_FALSE(needed_);
  EXPECT_EQ(Name(d.action), "RotateRight");

  // a failed interaction is the recovery's, not the obstacle rule's
  PolicyState pick = Started(*p, Net("PickupObject", FrontOfEach(), 0));
  absl::StatusOr<bool> needs = p->NeedsNetwork(pick, Failed(FailureReason::kNotVisible));
  ASSERT_TRUE(needs.ok());
  EXPECT_TRUE(*needs);
  d = Run(*p, pick, Failed(FailureReason::kNotVisible), Net("PickupObject", FrontOfEach(), 1), At(0));
  EXPECT_TRUE(d.network);
  EXPECT_TRUE(d.revisions.empty());
}

TEST_F(PolicyTest, WithoutTheObstacleRuleAFailedMoveNeedsTheNetwork) {
  auto p = Policy({});
  const model::StepOutput net = Net("MoveAhead", FrontOfEach(), -1, {{"RotateRight", 0.3f}});
  PolicyState s = Started(*p, net);
  absl::StatusOr<bool> needs = p->NeedsNetwork(s, Failed(FailureReason::kBlocked));
  ASSERT_TRUE(needs.ok()) << needs.status();
  EXPECT_TRUE(*needs);
  Decision d;
  // Decide wants the network's output, and only then
  EXPECT_EQ(p->Decide(s, Failed(FailureReason::kBlocked), At(0), nullptr, &d).code(),
            absl::StatusCode::kFailedPrecondition);
  d = Run(*p, s, Failed(FailureReason::kBlocked), net, At(0));
  EXPECT_TRUE(d.network);
  EXPECT_EQ(Name(d.action), "MoveAhead");
  EXPECT_TRUE(d.revisions.empty());

  auto obstacle = Policy({{"obstacle", "on"}});
  PolicyState t = Started(*obstacle, net);
  EXPECT_EQ(obstacle->Decide(t, Failed(FailureReason::kBlocked), At(0), &net, &d).code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(t.steps, 1);  // refused before anything changed
}

// ---------------------------------------------------------------- interaction_recovery

// Front logits 1, 3, 0.5, 2: the network takes detection 1, the best.
Scene Ranked() {
  return Scene{{{{kApple, 1.0f}, {kSink, 3.0f}, {kFridge, 0.5f}, {kLamp, 2.0f}}, {}, {}, {}}};
}
const std::map<std::string, float> kTurnLeftMost = {
    {"MoveAhead", 0.05f}, {"RotateLeft", 0.2f}, {"RotateRight", 0.1f}, {"PutObject", 0.15f}};

TEST_F(PolicyTest, InteractionRecoveryTriesTheNextBestObjectThenMoves) {
  auto p = Policy({{"interaction_recovery", "on"}, {"interaction_recovery.max_other_objects", "1"}});
  const model::StepOutput net = Net("PickupObject", Ranked(), 1, kTurnLeftMost);
  PolicyState s = Started(*p, net);

  absl::StatusOr<bool> needs = p->NeedsNetwork(s, Failed(FailureReason::kNotVisible));
  ASSERT_TRUE(needs.ok());
  EXPECT_FALSE(*needs);
  Decision d = Run(*p, s, Failed(FailureReason::kNotVisible), net, At(0));
  EXPECT_FALSE(needed_);
  EXPECT_FALSE(d.network);
  EXPECT_EQ(Name(d.action), "PickupObject");
  EXPECT_EQ(d.object.view, 0);
  EXPECT_EQ(d.object.index, 3);  // logit 2: the next best
  EXPECT_FLOAT_EQ(d.object.prob, FrontObjectProb(config_, net.object_logits, 3));
  ASSERT_EQ(d.revisions.size(), 1u);
  ExpectRevision(d, 0, "interaction_recovery", "other_object", A("PickupObject"), 1);
  EXPECT_EQ(s.last_object_index, 3);
  EXPECT_EQ(s.last_object_tag, kLamp);

  // that one fails too: one other object was tried, the rule moves
  d = Run(*p, s, Failed(FailureReason::kNotVisible), net, At(0));
  EXPECT_FALSE(needed_);
  EXPECT_EQ(Name(d.action), "RotateLeft");
  ExpectRevision(d, 0, "interaction_recovery", "move", A("PickupObject"), 3);
  EXPECT_EQ(s.last_object_index, -1);

  // the move fails: the recovery does not take it
  needs = p->NeedsNetwork(s, Failed(FailureReason::kBlocked));
  ASSERT_TRUE(needs.ok());
  EXPECT_TRUE(*needs);
}

TEST_F(PolicyTest, InteractionRecoveryTriesEachFrontObjectInOrderThenMoves) {
  auto p = Policy({{"interaction_recovery", "on"}, {"interaction_recovery.max_other_objects", "1024"}});
  model::StepOutput net = Net("PickupObject", Ranked(), 1, kTurnLeftMost);
  PolicyState s = Started(*p, net);
  std::vector<int> tried;
  for (int k = 0; k < 3; ++k) {
    const Decision d = Run(*p, s, Failed(FailureReason::kNotPickupable), net, At(0));
    EXPECT_EQ(Name(d.action), "PickupObject");
    ExpectRevision(d, 0, "interaction_recovery", "other_object", A("PickupObject"),
                   k == 0 ? 1 : tried.back());
    tried.push_back(d.object.index);
    EXPECT_EQ(d.step, k + 1);
  }
  EXPECT_EQ(tried, (std::vector<int>{3, 0, 2}));  // by logit, the network's own choice left out
  // every front object tried
  Decision d = Run(*p, s, Failed(FailureReason::kNotPickupable), net, At(0));
  EXPECT_EQ(Name(d.action), "RotateLeft");
  ExpectRevision(d, 0, "interaction_recovery", "move", A("PickupObject"), 2);

  // a fresh network step starts the tries over
  net = Net("OpenObject", Ranked(), 3, kTurnLeftMost);
  d = Run(*p, s, Succeeded(), net, At(90));
  EXPECT_TRUE(d.network);
  d = Run(*p, s, Failed(FailureReason::kNotOpenable), net, At(90));
  EXPECT_EQ(Name(d.action), "OpenObject");
  EXPECT_EQ(d.object.index, 1);
  ExpectRevision(d, 0, "interaction_recovery", "other_object", A("OpenObject"), 3);
}

TEST_F(PolicyTest, InteractionRecoveryTriesOnlyTheFrontViewsRealDetections) {
  auto p = Policy({{"interaction_recovery", "on"}, {"interaction_recovery.max_other_objects", "10"}});
  const Scene two{{{{kApple, 1.0f}, {kSink, 3.0f}}, {{kApple, 9.0f}}, {{kApple, 9.0f}}, {}}};
  const model::StepOutput net = Net("PickupObject", two, 1, kTurnLeftMost);
  PolicyState s = Started(*p, net, "Do it.", At(0, 2));
  Decision d = Run(*p, s, Failed(FailureReason::kNotVisible), net, At(0, 2));
  EXPECT_EQ(d.object.view, 0);
  EXPECT_EQ(d.object.index, 0);
  ExpectRevision(d, 0, "interaction_recovery", "other_object", A("PickupObject"), 1);
  // the only other real one failed too; the padded slots and the other views are never tried
  d = Run(*p, s, Failed(FailureReason::kNotVisible), net, At(0, 2));
  EXPECT_EQ(Name(d.action), "RotateLeft");
  ExpectRevision(d, 0, "interaction_recovery", "move", A("PickupObject"), 0);
}

TEST_F(PolicyTest, InteractionRecoveryWithNoOtherObjectsMovesAtOnce) {
  auto p = Policy({{"interaction_recovery", "on"}, {"interaction_recovery.max_other_objects", "0"}});
  const model::StepOutput net = Net("PickupObject", Ranked(), 1, kTurnLeftMost);
  PolicyState s = Started(*p, net);
  const Decision d = Run(*p, s, Failed(FailureReason::kNotVisible), net, At(0));
  EXPECT_FALSE(needed_);
  EXPECT_EQ(Name(d.action), "RotateLeft");
  ExpectRevision(d, 0, "interaction_recovery", "move", A("PickupObject"), 1);
}

TEST_F(PolicyTest, InteractionRecoveryByReasonMovesAtOnceWhenNoObjectCanHelp) {
  const model::StepOutput net = Net("PickupObject", Ranked(), 1, kTurnLeftMost);
  auto by_reason = Policy({{"interaction_recovery", "on"}, {"interaction_recovery.by_reason", "true"}});
  PolicyState s = Started(*by_reason, net);
  Decision d = Run(*by_reason, s, Failed(FailureReason::kHandFull), net, At(0));
  EXPECT_FALSE(needed_);
  EXPECT_EQ(Name(d.action), "RotateLeft");
  ExpectRevision(d, 0, "interaction_recovery", "move", A("PickupObject"), 1);
  // a reason another object may not meet: another object
  s = Started(*by_reason, net);
  d = Run(*by_reason, s, Failed(FailureReason::kNotPickupable), net, At(0));
  EXPECT_EQ(Name(d.action), "PickupObject");
  EXPECT_EQ(d.object.index, 3);

  // without by_reason the hand is not considered
  auto any = Policy({{"interaction_recovery", "on"}, {"interaction_recovery.by_reason", "false"}});
  s = Started(*any, net);
  d = Run(*any, s, Failed(FailureReason::kHandFull), net, At(0));
  EXPECT_EQ(Name(d.action), "PickupObject");
  EXPECT_EQ(d.object.index, 3);
  ExpectRevision(d, 0, "interaction_recovery", "other_object", A("PickupObject"), 1);
}

TEST_F(PolicyTest, InteractionRecoveryApproachMovesAheadTowardAnObjectTooFar) {
  const model::StepOutput net = Net("PickupObject", Ranked(), 1, kTurnLeftMost);
  auto approach = Policy({{"interaction_recovery", "on"},
                          {"interaction_recovery.max_other_objects", "0"},
                          {"interaction_recovery.approach", "true"}});
  PolicyState s = Started(*approach, net);
  Decision d = Run(*approach, s, Failed(FailureReason::kNotVisible), net, At(0));
  EXPECT_FALSE(needed_);
  EXPECT_EQ(Name(d.action), "MoveAhead");
  ExpectRevision(d, 0, "interaction_recovery", "approach", A("PickupObject"), 1);
  // another reason, or a cell ahead known blocked: the likeliest move
  s = Started(*approach, net);
  d = Run(*approach, s, Failed(FailureReason::kNotPickupable), net, At(0));
  EXPECT_EQ(Name(d.action), "RotateLeft");
  ExpectRevision(d, 0, "interaction_recovery", "move", A("PickupObject"), 1);
  s = Started(*approach, Net("MoveAhead", Ranked()));
  Run(*approach, s, Failed(FailureReason::kBlocked), net, At(0));  // no obstacle rule: the network's pickup
  d = Run(*approach, s, Failed(FailureReason::kNotVisible), net, At(0));
  EXPECT_EQ(Name(d.action), "RotateLeft");
  // without approach: the likeliest move
  auto plain = Policy({{"interaction_recovery", "on"}, {"interaction_recovery.max_other_objects", "0"}});
  s = Started(*plain, net);
  d = Run(*plain, s, Failed(FailureReason::kNotVisible), net, At(0));
  EXPECT_EQ(Name(d.action), "RotateLeft");
}

// ---------------------------------------------------------------- receptacle

TEST_F(PolicyTest, ReceptacleOpensAClosedReceptacleThenPutsIntoIt) {
  auto p = Policy({{"receptacle", "on"}});
  const model::StepOutput put = Net("PutObject", FrontOfEach(), 2);  // the fridge
  PolicyState s = Started(*p, put);
  absl::StatusOr<bool> needs = p->NeedsNetwork(s, Failed(FailureReason::kReceptacleClosed));
  ASSERT_TRUE(needs.ok());
  EXPECT_FALSE(*needs);
  Decision d = Run(*p, s, Failed(FailureReason::kReceptacleClosed), put, At(0));
  EXPECT_FALSE(needed_);
  EXPECT_FALSE(d.network);
  EXPECT_EQ(Name(d.action), "OpenObject");
  EXPECT_EQ(d.object.view, 0);
  EXPECT_EQ(d.object.index, 2);
  EXPECT_FLOAT_EQ(d.object.prob, FrontObjectProb(config_, put.object_logits, 2));
  ASSERT_EQ(d.revisions.size(), 1u);
  ExpectRevision(d, 0, "receptacle", "open", A("PutObject"), 2);

  // another reason is not the receptacle's
  s = Started(*p, put);
  needs = p->NeedsNetwork(s, Failed(FailureReason::kNotVisible));
  ASSERT_TRUE(needs.ok());
  EXPECT_TRUE(*needs);
}

TEST_F(PolicyTest, ReceptacleAlreadyOpenWithAnObjectInHandPutsItIn) {
  auto p = Policy({{"receptacle", "on"}});
  PolicyState s = Started(*p, Net("PickupObject", FrontOfEach(), 0));
  const model::StepOutput open = Net("OpenObject", FrontOfEach(), 2);
  Decision d = Run(*p, s, Succeeded(), open, At(0));
  EXPECT_TRUE(d.network);
  ASSERT_EQ(s.memory.holding(), true);
  absl::StatusOr<bool> needs = p->NeedsNetwork(s, Failed(FailureReason::kAlreadyOpen));
  ASSERT_TRUE(needs.ok());
  EXPECT_FALSE(*needs);
  d = Run(*p, s, Failed(FailureReason::kAlreadyOpen), open, At(0));
  EXPECT_FALSE(d.network);
  EXPECT_EQ(Name(d.action), "PutObject");
  EXPECT_EQ(d.object.index, 2);
  ExpectRevision(d, 0, "receptacle", "put", A("OpenObject"), 2);
}

TEST_F(PolicyTest, ReceptacleAlreadyOpenWithAnEmptyHandIsNotTaken) {
  auto p = Policy({{"receptacle", "on"}});
  const model::StepOutput open = Net("OpenObject", FrontOfEach(), 2);
  PolicyState s = Started(*p, open);  // a session starts empty-handed
  ASSERT_EQ(s.memory.holding(), false);
  absl::StatusOr<bool> needs = p->NeedsNetwork(s, Failed(FailureReason::kAlreadyOpen));
  ASSERT_TRUE(needs.ok());
  EXPECT_TRUE(*needs);
  // with the recovery on, the recovery takes it
  auto both = Policy({{"receptacle", "on"}, {"interaction_recovery", "on"}});
  s = Started(*both, open);
  const Decision d = Run(*both, s, Failed(FailureReason::kAlreadyOpen), open, At(0));
  EXPECT_FALSE(needed_);
  EXPECT_EQ(Name(d.action), "OpenObject");
  EXPECT_NE(d.object.index, 2);
  ASSERT_EQ(d.revisions.size(), 1u);
  EXPECT_EQ(d.revisions[0].rule, "interaction_recovery");
}

TEST_F(PolicyTest, ReceptacleRunsBeforeTheRecoveryAndItsObjectCountsAsTried) {
  auto p = Policy({{"receptacle", "on"}, {"interaction_recovery", "on"}});
  const model::StepOutput put = Net("PutObject", FrontOfEach(), 2, kTurnLeftMost);
  PolicyState s = Started(*p, put);
  Decision d = Run(*p, s, Failed(FailureReason::kReceptacleClosed), put, At(0));
  EXPECT_EQ(Name(d.action), "OpenObject");
  ASSERT_EQ(d.revisions.size(), 1u);
  EXPECT_EQ(d.revisions[0].rule, "receptacle");
  // it will not open: the recovery opens the next best other object
  d = Run(*p, s, Failed(FailureReason::kNotOpenable), put, At(0));
  EXPECT_EQ(Name(d.action), "OpenObject");
  EXPECT_EQ(d.object.index, 0);  // the apple, logit 2
  ExpectRevision(d, 0, "interaction_recovery", "other_object", A("OpenObject"), 2);
}

// ---------------------------------------------------------------- known_failure

TEST_F(PolicyTest, KnownFailureTurnsAMoveIntoABlockedCell) {
  auto p = Policy({{"known_failure", "on"}});
  const model::StepOutput ahead =
      Net("MoveAhead", FrontOfEach(), -1, {{"RotateLeft", 0.1f}, {"RotateRight", 0.2f}, {"LookUp", 0.3f}});
  PolicyState s = Started(*p, ahead);
  // the network insists, at the same pose
  Decision d = Run(*p, s, Failed(FailureReason::kBlocked), ahead, At(0));
  EXPECT_TRUE(needed_);
  EXPECT_TRUE(d.network);
  EXPECT_EQ(Name(d.action), "RotateRight");  // a turn, the likelier; LookUp is no move
  ASSERT_EQ(d.revisions.size(), 1u);
  ExpectRevision(d, 0, "known_failure", "blocked", A("MoveAhead"), -1);
  // facing another way the cell ahead is not known blocked
  d = Run(*p, s, Succeeded(), ahead, At(90));
  EXPECT_EQ(Name(d.action), "MoveAhead");
  EXPECT_TRUE(d.revisions.empty());
}

TEST_F(PolicyTest, KnownFailureReplacesAPutWithAnEmptyHand) {
  auto p = Policy({{"known_failure", "on"}});
  PolicyState s = p->NewState("Put an apple in the sink.", {"Put it in the sink.", "stop."});
  const Decision d = Run(*p, s, First(), Net("PutObject", FrontOfEach(), 1, {{"PickupObject", 0.3f}}), At(0));
  EXPECT_TRUE(d.network);
  EXPECT_EQ(Name(d.action), "PickupObject");
  EXPECT_EQ(d.object.index, 1);  // the object stays
  ASSERT_EQ(d.revisions.size(), 1u);
  ExpectRevision(d, 0, "known_failure", "hand_empty", A("PutObject"), 1);
  // with the apple in hand the put stands
  PolicyState held = Started(*p, Net("PickupObject", FrontOfEach(), 0));
  const Decision put = Run(*p, held, Succeeded(), Net("PutObject", FrontOfEach(), 1), At(0));
  EXPECT_EQ(Name(put.action), "PutObject");
  EXPECT_TRUE(put.revisions.empty());
}

TEST_F(PolicyTest, KnownFailureReplacesALookPastTheCamerasLimit) {
  auto p = Policy({{"known_failure", "on"}});
  const model::StepOutput down = Net("LookDown", FrontOfEach(), -1, {{"LookUp", 0.4f}, {"RotateLeft", 0.3f}});
  PolicyState s = Started(*p, down, "Do it.", At(0, 4, 60));
  Decision d = Run(*p, s, Failed(FailureReason::kHorizonLimit), down, At(0, 4, 60));
  EXPECT_EQ(Name(d.action), "RotateLeft");  // the likeliest move; LookUp is no move
  ExpectRevision(d, 0, "known_failure", "horizon_limit", A("LookDown"), -1);
  d = Run(*p, s, Succeeded(), down, At(0, 4, 30));  // looking further up it may
  EXPECT_EQ(Name(d.action), "LookDown");
  EXPECT_TRUE(d.revisions.empty());
}

// ---------------------------------------------------------------- loop_escape

TEST_F(PolicyTest, LoopEscapeTakesTheLeastWornMoveAfterTooManyArrivals) {
  auto p = Policy({{"loop_escape", "on"}});  // arrivals = 4
  // the network turns right forever, RotateLeft the likelier of the others
  const model::StepOutput right =
      Net("RotateRight", FrontOfEach(), -1, {{"MoveAhead", 0.1f}, {"RotateLeft", 0.2f}});
  PolicyState s = p->NewState("Find the apple.", {"Look around.", "stop."});
  Decision d;
  for (int t = 0; t < 12; ++t) {
    d = Run(*p, s, t == 0 ? First() : Succeeded(), right, At(static_cast<float>(90 * (t % 4))));
    EXPECT_EQ(Name(d.action), "RotateRight") << t;
    EXPECT_TRUE(d.revisions.empty()) << t;
  }
  EXPECT_EQ(s.memory.ArrivalsHere(0), 3);
  // the fourth arrival at the start facing yaw 0: MoveAhead leads where the agent has not been
  d = Run(*p, s, Succeeded(), right, At(0));
  EXPECT_EQ(s.memory.ArrivalsHere(0), 4);
  EXPECT_TRUE(d.network);
  EXPECT_EQ(Name(d.action), "MoveAhead");
  ASSERT_EQ(d.revisions.size(), 1u);
  ExpectRevision(d, 0, "loop_escape", "least_worn", A("RotateRight"), -1);
}

TEST_F(PolicyTest, LoopEscapeStartsAtTheSetArrivalsAndOnlyForMoves) {
  auto p = Policy({{"loop_escape", "on"}, {"loop_escape.arrivals", "2"}});
  const model::StepOutput left = Net("RotateLeft", FrontOfEach(), -1, {{"MoveAhead", 0.1f}});
  PolicyState s = p->NewState("Find the apple.", {"Look around.", "stop."});
  Decision d;
  for (int t = 0; t < 4; ++t) {
    d = Run(*p, s, t == 0 ? First() : Succeeded(), left, At(static_cast<float>(-90 * t)));
    EXPECT_TRUE(d.revisions.empty()) << t;
  }
  d = Run(*p, s, Succeeded(), left, At(0));  // the second arrival facing yaw 0
  EXPECT_EQ(Name(d.action), "MoveAhead");
  ExpectRevision(d, 0, "loop_escape", "least_worn", A("RotateLeft"), -1);
  // an interaction is not a move: it stands
  PolicyState t = p->NewState("Find the apple.", {"Look around.", "stop."});
  for (int k = 0; k < 4; ++k) {
    Run(*p, t, k == 0 ? First() : Succeeded(), left, At(static_cast<float>(-90 * k)));
  }
  d = Run(*p, t, Succeeded(), Net("PickupObject", FrontOfEach(), 0), At(0));
  EXPECT_EQ(Name(d.action), "PickupObject");
  EXPECT_TRUE(d.revisions.empty());
}

// ---------------------------------------------------------------- object_grounding

constexpr const char* kPutAppleInSink = "Put an apple in the sink.";

TEST_F(PolicyTest, ObjectGroundingMovesAnInteractionToANamedFrontObject) {
  auto p = Policy({{"object_grounding", "on"}});
  // the network picks up the sink; an apple is in front, a likelier one further
  const Scene scene{{{{kSink, 3.0f}, {kApple, 1.0f}, {kFridge, 2.0f}, {kApple, 1.5f}}, {}, {}, {}}};
  PolicyState s = p->NewState(kPutAppleInSink, {"Go to the counter.", "stop."});
  const model::StepOutput pick = Net("PickupObject", scene, 0);
  const Decision d = Run(*p, s, First(), pick, At(0));
  EXPECT_TRUE(d.network);
  EXPECT_EQ(Name(d.action), "PickupObject");
  EXPECT_EQ(d.object.view, 0);
  EXPECT_EQ(d.object.index, 3);
  EXPECT_FLOAT_EQ(d.object.prob, FrontObjectProb(config_, pick.object_logits, 3));
  ASSERT_EQ(d.revisions.size(), 1u);
  ExpectRevision(d, 0, "object_grounding", "other_object", A("PickupObject"), 0);
  // the step acted on it
  EXPECT_EQ(s.last_object_index, 3);
  EXPECT_EQ(s.last_object_tag, kApple);
}

TEST_F(PolicyTest, ObjectGroundingLeavesNamedOrUngroundedChoices) {
  auto p = Policy({{"object_grounding", "on"}});
  const Scene scene{{{{kSink, 3.0f}, {kApple, 1.0f}}, {}, {}, {}}};
  // on an apple already
  PolicyState s = p->NewState(kPutAppleInSink, {"Go to the counter.", "stop."});
  Decision d = Run(*p, s, First(), Net("PickupObject", scene, 1), At(0, 2));
  EXPECT_EQ(d.object.index, 1);
  EXPECT_TRUE(d.revisions.empty());
  // the texts name no class PickupObject targets
  s = p->NewState("Go to the sink.", {"Walk over.", "stop."});
  d = Run(*p, s, First(), Net("PickupObject", scene, 0), At(0, 2));
  EXPECT_EQ(d.object.index, 0);
  EXPECT_TRUE(d.revisions.empty());
  // an action with no target classes
  s = p->NewState(kPutAppleInSink, {"Go to the counter.", "stop."});
  d = Run(*p, s, First(), Net("SliceObject", scene, 0), At(0, 2));
  EXPECT_TRUE(d.revisions.empty());
  // the present instruction names it
  s = p->NewState("Do the task.", {"Pick up the apple.", "stop."});
  d = Run(*p, s, First(), Net("PickupObject", scene, 0), At(0, 2));
  EXPECT_EQ(d.object.index, 1);
  ExpectRevision(d, 0, "object_grounding", "other_object", A("PickupObject"), 0);
}

TEST_F(PolicyTest, ObjectGroundingTurnsTowardANamedObjectInAnotherView) {
  auto p = Policy({{"object_grounding", "on"}});
  const std::map<std::string, float> turns = {{"RotateLeft", 0.2f}, {"RotateRight", 0.1f}};
  const std::vector<Det> front = {{kSink, 3.0f}, {kFridge, 1.0f}};
  struct Case {
    int view;
    const char* turn;
  };
  // right: RotateRight; left: RotateLeft; back: the less worn turn, here the likelier
  for (const Case& c : {Case{1, "RotateRight"}, Case{3, "RotateLeft"}, Case{2, "RotateLeft"}}) {
    Scene scene{{front, {}, {}, {}}};
    scene[static_cast<size_t>(c.view)] = {{kSink, 0.5f}, {kApple, 0.1f}};
    PolicyState s = p->NewState(kPutAppleInSink, {"Go to the counter.", "stop."});
    const Decision d = Run(*p, s, First(), Net("PickupObject", scene, 0, turns), At(0, 2));
    EXPECT_EQ(Name(d.action), c.turn) << "view " << c.view;
    ASSERT_EQ(d.revisions.size(), 1u);
    ExpectRevision(d, 0, "object_grounding", "turn_to_object", A("PickupObject"), 0);
    EXPECT_EQ(s.last_object_index, -1);
  }
}

TEST_F(PolicyTest, ObjectGroundingSearchesWhenNoNamedObjectIsInView) {
  auto p = Policy({{"object_grounding", "on"}});
  const Scene scene{{{{kSink, 3.0f}, {kFridge, 1.0f}}, {{kSink, 1.0f}}, {}, {{kLamp, 1.0f}}}};
  PolicyState s = p->NewState(kPutAppleInSink, {"Go to the counter.", "stop."});
  // every move as worn: the likeliest, LookUp no move
  const Decision d =
      Run(*p, s, First(),
          Net("PickupObject", scene, 0,
              {{"LookUp", 0.3f}, {"RotateLeft", 0.1f}, {"MoveAhead", 0.2f}, {"RotateRight", 0.05f}}),
          At(0, 2));
  EXPECT_EQ(Name(d.action), "MoveAhead");
  ExpectRevision(d, 0, "object_grounding", "search", A("PickupObject"), 0);
}

TEST_F(PolicyTest, ObjectGroundingKeepsTheRecoverysRetriesToNamedObjects) {
  // the network picks up an apple; the next best is the sink, then another apple
  const Scene scene{{{{kApple, 3.0f}, {kSink, 2.0f}, {kApple, 1.0f}, {kFridge, 0.5f}}, {}, {}, {}}};
  const model::StepOutput pick = Net("PickupObject", scene, 0, kTurnLeftMost);
  auto both = Policy({{"object_grounding", "on"},
                      {"interaction_recovery", "on"},
                      {"interaction_recovery.max_other_objects", "1024"}});
  PolicyState s = Started(*both, pick, kPutAppleInSink);
  Decision d = Run(*both, s, Failed(FailureReason::kNotVisible), pick, At(0));
  EXPECT_FALSE(needed_);
  EXPECT_EQ(Name(d.action), "PickupObject");
  EXPECT_EQ(d.object.index, 2);
  ASSERT_EQ(d.revisions.size(), 1u);  // the recovery's; the grounding revises no recovery
  ExpectRevision(d, 0, "interaction_recovery", "other_object", A("PickupObject"), 0);
  // no other apple: the rule moves
  d = Run(*both, s, Failed(FailureReason::kNotVisible), pick, At(0));
  EXPECT_EQ(Name(d.action), "RotateLeft");
  ExpectRevision(d, 0, "interaction_recovery", "move", A("PickupObject"), 2);

  // the recovery alone takes the sink next
  auto recovery = Policy({{"interaction_recovery", "on"}});
  s = Started(*recovery, pick, kPutAppleInSink);
  d = Run(*recovery, s, Failed(FailureReason::kNotVisible), pick, At(0));
  EXPECT_EQ(d.object.index, 1);
}

// ---------------------------------------------------------------- early_stop

TEST_F(PolicyTest, EarlyStopPutsTheHeldObjectWhereTheGoalSays) {
  auto p = Policy({{"early_stop", "on"}});
  const Scene scene{{{{kApple, 3.0f}, {kFridge, 2.0f}, {kSink, 1.0f}, {kSink, 0.5f}}, {}, {}, {}}};
  PolicyState s = Started(*p, Net("PickupObject", scene, 0), kPutAppleInSink);
  EXPECT_EQ(s.last_object_tag, kApple);
  const model::StepOutput stop = Net("Stop", scene);
  const Decision d = Run(*p, s, Succeeded(), stop, At(0));
  ASSERT_EQ(s.memory.holding(), true);
  EXPECT_EQ(s.memory.hand().held, kApple);
  EXPECT_TRUE(d.network);
  EXPECT_EQ(Name(d.action), "PutObject");
  EXPECT_EQ(d.object.view, 0);
  EXPECT_EQ(d.object.index, 2);  // the likelier sink; not the fridge, which the goal does not name
  EXPECT_FLOAT_EQ(d.object.prob, FrontObjectProb(config_, stop.object_logits, 2));
  ASSERT_EQ(d.revisions.size(), 1u);
  ExpectRevision(d, 0, "early_stop", "put_before_stop", A("Stop"), -1);
  EXPECT_EQ(s.stops_grounded, 1);
}

TEST_F(PolicyTest, EarlyStopTurnsTowardTheReceptacle) {
  auto p = Policy({{"early_stop", "on"}});
  const Scene scene{{{{kApple, 3.0f}, {kFridge, 2.0f}}, {{kSink, 1.0f}}, {}, {}}};
  PolicyState s = Started(*p, Net("PickupObject", scene, 0), kPutAppleInSink, At(0, 2));
  const Decision d = Run(*p, s, Succeeded(), Net("Stop", scene), At(0, 2));
  EXPECT_EQ(Name(d.action), "RotateRight");
  ExpectRevision(d, 0, "early_stop", "turn_to_object", A("Stop"), -1);
}

TEST_F(PolicyTest, EarlyStopKeepsTheStopOfALookAtGoal) {
  auto p = Policy({{"early_stop", "on"}});
  for (const char* goal : {"Look at the apple under the lamp.",
                           "Look at the apple by the sink under the lamp.", "Walk to the table."}) {
    PolicyState s = Started(*p, Net("PickupObject", FrontOfEach(), 0), goal);
    const Decision d = Run(*p, s, Succeeded(), Net("Stop", FrontOfEach()), At(0));
    ASSERT_EQ(s.memory.holding(), true);
    EXPECT_EQ(Name(d.action), "Stop") << goal;
    EXPECT_TRUE(d.revisions.empty()) << goal;
  }
  // an empty hand that put nothing down stops too
  PolicyState empty = p->NewState(kPutAppleInSink, {"Go.", "stop."});
  const Decision d = Run(*p, empty, First(), Net("Stop", FrontOfEach()), At(0));
  EXPECT_EQ(Name(d.action), "Stop");
  EXPECT_TRUE(d.revisions.empty());
}

TEST_F(PolicyTest, EarlyStopRevisesMaxStopsStopsAtMost) {
  auto p = Policy({{"early_stop", "on"}, {"early_stop.max_stops", "2"}});
  PolicyState s = Started(*p, Net("PickupObject", FrontOfEach(), 0), kPutAppleInSink);
  const model::StepOutput stop = Net("Stop", FrontOfEach());
  Outcome outcome = Succeeded();
  for (int k = 0; k < 2; ++k) {
    const Decision d = Run(*p, s, outcome, stop, At(0));
    EXPECT_EQ(Name(d.action), "PutObject") << k;
    EXPECT_EQ(d.object.index, 1) << k;
    ExpectRevision(d, 0, "early_stop", "put_before_stop", A("Stop"), -1);
    outcome = Failed(FailureReason::kReceptacleFull);  // the apple stays in hand
  }
  EXPECT_EQ(s.stops_grounded, 2);
  const Decision d = Run(*p, s, outcome, stop, At(0));
  ASSERT_EQ(s.memory.holding(), true);
  EXPECT_EQ(Name(d.action), "Stop");
  EXPECT_TRUE(d.revisions.empty());
}

TEST_F(PolicyTest, EarlyStopTakesBackAnObjectPutIntoAReceptacleTheGoalDoesNotName) {
  auto p = Policy({{"early_stop", "on"}});
  const Scene scene{{{{kApple, 3.0f}, {kFridge, 2.0f}, {kSink, 1.0f}}, {}, {}, {}}};
  PolicyState s = Started(*p, Net("PickupObject", scene, 0), kPutAppleInSink, At(0, 3));
  Run(*p, s, Succeeded(), Net("PutObject", scene, 1), At(0, 3));    // into the fridge
  Run(*p, s, Succeeded(), Net("CloseObject", scene, 1), At(0, 3));  // and closed it
  Decision d = Run(*p, s, Succeeded(), Net("Stop", scene), At(0, 3));
  EXPECT_EQ(s.memory.hand().put, kApple);
  EXPECT_EQ(s.memory.hand().put_into, kFridge);
  EXPECT_EQ(Name(d.action), "OpenObject");
  EXPECT_EQ(d.object.index, 1);
  ExpectRevision(d, 0, "early_stop", "undo_put", A("Stop"), -1);
  d = Run(*p, s, Succeeded(), Net("Stop", scene), At(0, 3));  // opened: take the apple
  EXPECT_EQ(Name(d.action), "PickupObject");
  EXPECT_EQ(d.object.index, 0);
  ExpectRevision(d, 0, "early_stop", "undo_put", A("Stop"), -1);
  d = Run(*p, s, Succeeded(), Net("Stop", scene), At(0, 3));  // in hand: into the sink
  EXPECT_EQ(Name(d.action), "PutObject");
  EXPECT_EQ(d.object.index, 2);
  ExpectRevision(d, 0, "early_stop", "put_before_stop", A("Stop"), -1);
  d = Run(*p, s, Succeeded(), Net("Stop", scene), At(0, 3));  // where the goal says: stop
  EXPECT_EQ(Name(d.action), "Stop");
  EXPECT_TRUE(d.revisions.empty());
}

TEST_F(PolicyTest, EarlyStopLookAtPicksTheObjectUpThenLightsTheLamp) {
  constexpr const char* kLookAtApple = "Look at the apple under the lamp.";
  auto p = Policy({{"early_stop", "on"}, {"early_stop.look_at", "true"}});
  PolicyState s = Started(*p, Net("MoveAhead", FrontOfEach()), kLookAtApple);
  Decision d = Run(*p, s, Succeeded(), Net("Stop", FrontOfEach()), At(0));  // empty-handed
  EXPECT_EQ(Name(d.action), "PickupObject");
  EXPECT_EQ(d.object.index, 0);
  ExpectRevision(d, 0, "early_stop", "pick_before_stop", A("Stop"), -1);
  d = Run(*p, s, Succeeded(), Net("Stop", FrontOfEach()), At(0));  // in hand, nothing lit
  EXPECT_EQ(Name(d.action), "ToggleObjectOn");
  EXPECT_EQ(d.object.index, 3);
  ExpectRevision(d, 0, "early_stop", "light_before_stop", A("Stop"), -1);
  d = Run(*p, s, Succeeded(), Net("Stop", FrontOfEach()), At(0));
  EXPECT_TRUE(s.memory.lit());
  EXPECT_EQ(Name(d.action), "Stop");
  EXPECT_TRUE(d.revisions.empty());
  EXPECT_EQ(s.stops_grounded, 2);

  // a lamp lit before the object was taken stays lit
  s = Started(*p, Net("ToggleObjectOn", FrontOfEach(), 3), kLookAtApple);
  Run(*p, s, Succeeded(), Net("PickupObject", FrontOfEach(), 0), At(0));
  d = Run(*p, s, Succeeded(), Net("Stop", FrontOfEach()), At(0));
  EXPECT_EQ(Name(d.action), "Stop");
  EXPECT_TRUE(d.revisions.empty());

  // without look_at the Stop stands (EarlyStopKeepsTheStopOfALookAtGoal with the object in hand)
  auto off = Policy({{"early_stop", "on"}});
  s = Started(*off, Net("MoveAhead", FrontOfEach()), kLookAtApple);
  d = Run(*off, s, Succeeded(), Net("Stop", FrontOfEach()), At(0));
  EXPECT_EQ(Name(d.action), "Stop");
  EXPECT_TRUE(d.revisions.empty());
}

TEST_F(PolicyTest, EarlyStopMovableCarriesTheReceptacleToWhereTheGoalSays) {
  constexpr const char* kAppleInMugInSink = "Put an apple in a mug in the sink.";
  const Scene scene{{{{kApple, 3.0f}, {kMug, 2.0f}, {kFridge, 1.5f}, {kSink, 1.0f}}, {}, {}, {}}};
  auto p = Policy({{"early_stop", "on"}, {"early_stop.movable", "true"}});
  PolicyState s = Started(*p, Net("PickupObject", scene, 0), kAppleInMugInSink);
  Run(*p, s, Succeeded(), Net("PutObject", scene, 1), At(0));  // the apple into the mug
  Decision d = Run(*p, s, Succeeded(), Net("Stop", scene), At(0));
  EXPECT_EQ(Name(d.action), "PickupObject");
  EXPECT_EQ(d.object.index, 1);
  ExpectRevision(d, 0, "early_stop", "carry_receptacle", A("Stop"), -1);
  d = Run(*p, s, Succeeded(), Net("Stop", scene), At(0));  // the mug in hand: into the sink
  EXPECT_EQ(s.memory.hand().held, kMug);
  EXPECT_EQ(Name(d.action), "PutObject");
  EXPECT_EQ(d.object.index, 3);  // not the mug itself, nor the fridge
  ExpectRevision(d, 0, "early_stop", "put_before_stop", A("Stop"), -1);
  d = Run(*p, s, Succeeded(), Net("Stop", scene), At(0));
  EXPECT_EQ(Name(d.action), "Stop");
  EXPECT_TRUE(d.revisions.empty());

  // the mug went into the sink first, then the apple into it: done
  s = Started(*p, Net("PickupObject", scene, 1), kAppleInMugInSink);
  Run(*p, s, Succeeded(), Net("PutObject", scene, 3), At(0));
  Run(*p, s, Succeeded(), Net("PickupObject", scene, 0), At(0));
  Run(*p, s, Succeeded(), Net("PutObject", scene, 1), At(0));
  d = Run(*p, s, Succeeded(), Net("Stop", scene), At(0));
  EXPECT_EQ(Name(d.action), "Stop");
  EXPECT_TRUE(d.revisions.empty());

  // a goal with nowhere else to put the mug, or movable off: the Stop stands
  auto off = Policy({{"early_stop", "on"}});
  for (const auto& [policy, goal] :
       {std::pair{p.get(), "Put an apple in a mug."}, std::pair{off.get(), kAppleInMugInSink}}) {
    s = Started(*policy, Net("PickupObject", scene, 0), goal);
    Run(*policy, s, Succeeded(), Net("PutObject", scene, 1), At(0));
    d = Run(*policy, s, Succeeded(), Net("Stop", scene), At(0));
    EXPECT_EQ(Name(d.action), "Stop") << goal;
    EXPECT_TRUE(d.revisions.empty()) << goal;
  }
}

TEST_F(PolicyTest, EarlyStopSecondObjectFetchesAnotherOfTheClassThenPutsItDown) {
  constexpr const char* kTwoApplesInSink = "Put two apples in the sink.";
  const Scene scene{{{{kApple, 3.0f}, {kSink, 1.0f}}, {{kApple, 2.0f}}, {}, {}}};
  auto p = Policy({{"early_stop", "on"}, {"early_stop.second_object", "true"}});
  PolicyState s = Started(*p, Net("PickupObject", scene, 0), kTwoApplesInSink, At(0, 2));
  Run(*p, s, Succeeded(), Net("PutObject", scene, 1), At(0, 2));
  // where it put the first down, facing it: the apple in front is that one
  Decision d = Run(*p, s, Succeeded(), Net("Stop", scene), At(0, 2));
  EXPECT_TRUE(s.memory.AtLastPut(0));
  EXPECT_EQ(Name(d.action), "RotateRight");
  ExpectRevision(d, 0, "early_stop", "turn_to_object", A("Stop"), -1);
  // turned: the apple now in front is another
  d = Run(*p, s, Succeeded(), Net("Stop", scene), At(90, 2));
  EXPECT_FALSE(s.memory.AtLastPut(90));
  EXPECT_EQ(Name(d.action), "PickupObject");
  EXPECT_EQ(d.object.index, 0);
  ExpectRevision(d, 0, "early_stop", "fetch_second", A("Stop"), -1);
  d = Run(*p, s, Succeeded(), Net("Stop", scene), At(90, 2));
  EXPECT_EQ(Name(d.action), "PutObject");
  EXPECT_EQ(d.object.index, 1);
  ExpectRevision(d, 0, "early_stop", "put_before_stop", A("Stop"), -1);
  d = Run(*p, s, Succeeded(), Net("Stop", scene), At(90, 2));  // two in the sink
  EXPECT_EQ(Name(d.action), "Stop");
  EXPECT_TRUE(d.revisions.empty());

  // one object asked for, or second_object off: the Stop after one put stands
  auto off = Policy({{"early_stop", "on"}});
  for (const auto& [policy, goal] :
       {std::pair{p.get(), kPutAppleInSink}, std::pair{off.get(), kTwoApplesInSink}}) {
    s = Started(*policy, Net("PickupObject", scene, 0), goal, At(0, 2));
    Run(*policy, s, Succeeded(), Net("PutObject", scene, 1), At(0, 2));
    d = Run(*policy, s, Succeeded(), Net("Stop", scene), At(90, 2));
    EXPECT_EQ(Name(d.action), "Stop") << goal;
    EXPECT_TRUE(d.revisions.empty()) << goal;
  }
}

TEST_F(PolicyTest, EarlyStopPickTakesTheGoalsObjectBeforeAnythingWasPut) {
  const Scene scene{{{{kMug, 3.0f}, {kApple, 2.0f}, {kSink, 1.0f}}, {}, {}, {}}};
  auto p = Policy({{"early_stop", "on"}, {"early_stop.pick", "true"}});
  PolicyState s = Started(*p, Net("MoveAhead", scene), "Put an apple in a mug.");
  Decision d = Run(*p, s, Succeeded(), Net("Stop", scene), At(0));
  EXPECT_EQ(Name(d.action), "PickupObject");
  EXPECT_EQ(d.object.index, 1);  // the apple: the goal puts things in the likelier mug
  ExpectRevision(d, 0, "early_stop", "pick_before_stop", A("Stop"), -1);
  // a mug that is the object itself is taken
  s = Started(*p, Net("MoveAhead", scene), "Put a mug in the sink.");
  d = Run(*p, s, Succeeded(), Net("Stop", scene), At(0));
  EXPECT_EQ(Name(d.action), "PickupObject");
  EXPECT_EQ(d.object.index, 0);
  // once something was put, an empty hand stops; so does pick off
  s = Started(*p, Net("PickupObject", scene, 1), kPutAppleInSink);
  Run(*p, s, Succeeded(), Net("PutObject", scene, 2), At(0));
  d = Run(*p, s, Succeeded(), Net("Stop", scene), At(0));
  EXPECT_EQ(Name(d.action), "Stop");
  auto off = Policy({{"early_stop", "on"}});
  s = Started(*off, Net("MoveAhead", scene), kPutAppleInSink);
  d = Run(*off, s, Succeeded(), Net("Stop", scene), At(0));
  EXPECT_EQ(Name(d.action), "Stop");
  EXPECT_TRUE(d.revisions.empty());
}

TEST_F(PolicyTest, EarlyStopSkipSourceDoesNotPutTheObjectBackWhereItCameFrom) {
  constexpr const char* kFromFridgeToSink = "Move an apple from the fridge to the sink.";
  const Scene scene{{{{kApple, 3.0f}, {kFridge, 2.0f}, {kSink, 1.0f}}, {}, {}, {}}};
  auto p = Policy({{"early_stop", "on"}, {"early_stop.skip_source", "true"}});
  PolicyState s = Started(*p, Net("PickupObject", scene, 0), kFromFridgeToSink);
  Decision d = Run(*p, s, Succeeded(), Net("Stop", scene), At(0));
  EXPECT_EQ(Name(d.action), "PutObject");
  EXPECT_EQ(d.object.index, 2);  // the sink, though the fridge is likelier
  // put back into the fridge: taken out again
  s = Started(*p, Net("PickupObject", scene, 0), kFromFridgeToSink);
  Run(*p, s, Succeeded(), Net("PutObject", scene, 1), At(0));
  d = Run(*p, s, Succeeded(), Net("Stop", scene), At(0));
  EXPECT_EQ(Name(d.action), "PickupObject");
  ExpectRevision(d, 0, "early_stop", "undo_put", A("Stop"), -1);
  // without skip_source the fridge is a named place to put it
  auto off = Policy({{"early_stop", "on"}});
  s = Started(*off, Net("PickupObject", scene, 0), kFromFridgeToSink);
  d = Run(*off, s, Succeeded(), Net("Stop", scene), At(0));
  EXPECT_EQ(Name(d.action), "PutObject");
  EXPECT_EQ(d.object.index, 1);
}

// ---------------------------------------------------------------- instruction_stall

TEST_F(PolicyTest, InstructionStallGivesUpAStalledInstructionButNeverForStop) {
  auto p = Policy({{"instruction_stall", "on"}, {"instruction_stall.steps", "3"}});
  PolicyState s = p->NewState("Go.", {"one.", "two.", "three.", "stop."});
  const model::StepOutput walk = Net("MoveAhead", FrontOfEach());
  std::vector<int> used, stalled;
  for (int t = 0; t < 12; ++t) {
    const Decision d = Run(*p, s, t == 0 ? First() : Succeeded(), walk, At(0));
    EXPECT_EQ(Name(d.action), "MoveAhead");
    used.push_back(d.instruction_index);
    if (d.revised_by("instruction_stall")) {
      stalled.push_back(t);
      ASSERT_EQ(d.revisions.size(), 1u);
      ExpectRevision(d, 0, "instruction_stall", "stalled", A("MoveAhead"), -1);
      EXPECT_EQ(d.next_instruction, d.instruction_index + 1);
      EXPECT_TRUE(d.advanced());
    } else {
      EXPECT_EQ(d.next_instruction, d.instruction_index);
    }
    if (t == 2) {
      EXPECT_EQ(d.instruction_index, 0);
      EXPECT_EQ(d.next_instruction, 1);
    }
  }
  // three steps at "one.", three at "two.", then "three." to the end
  EXPECT_EQ(stalled, (std::vector<int>{2, 5}));
  EXPECT_EQ(used, (std::vector<int>{0, 0, 0, 1, 1, 1, 2, 2, 2, 2, 2, 2}));
  EXPECT_EQ(s.instruction, 2);
}

TEST_F(PolicyTest, InstructionStallWaitsOnAnInstructionWithAnInteraction) {
  auto p = Policy({{"instruction_stall", "on"}, {"instruction_stall.steps", "3"}});
  PolicyState s = p->NewState("Go.", {"one.", "two.", "stop."});
  Run(*p, s, First(), Net("PickupObject", FrontOfEach(), 0), At(0));
  for (int t = 0; t < 5; ++t) {
    const Decision d = Run(*p, s, Succeeded(), Net("MoveAhead", FrontOfEach()), At(0));
    EXPECT_TRUE(d.revisions.empty()) << t;
    EXPECT_EQ(d.next_instruction, 0);
  }
  // the network's own advance is no stall
  PolicyState n = p->NewState("Go.", {"one.", "two.", "three.", "stop."});
  model::StepOutput advance = Net("MoveAhead", FrontOfEach());
  advance.advanced = true;
  for (int t = 0; t < 2; ++t) {
    Run(*p, n, t == 0 ? First() : Succeeded(), Net("MoveAhead", FrontOfEach()), At(0));
  }
  const Decision d = Run(*p, n, Succeeded(), advance, At(0));
  EXPECT_EQ(d.next_instruction, 1);
  EXPECT_TRUE(d.revisions.empty());
}

// ---------------------------------------------------------------- presets

// One step of a script: the outcome of the session's last action, and the network's output if needed.
struct ScriptStep {
  Outcome outcome;
  const char* action;
  int object;
  float yaw;
};

std::vector<ScriptStep> Script() {
  using R = FailureReason;
  return {
      {First(), "PutObject", 1, 0},  // empty-handed
      {Failed(R::kHandEmpty), "PutObject", 1, 0},
      {Failed(R::kNotVisible), "PickupObject", 0, 0},
      {Succeeded(), "MoveAhead", -1, 0},
      {Failed(R::kBlocked), "MoveAhead", -1, 0},
      {Succeeded(), "RotateRight", -1, 90},
      {Succeeded(), "PickupObject", 0, 90},
      {Failed(R::kNotVisible), "PickupObject", 0, 90},
      {Succeeded(), "PickupObject", 0, 90},
      {Succeeded(), "Stop", -1, 90},  // with an apple in hand, maybe
      {Succeeded(), "RotateRight", -1, 180},
      {Succeeded(), "RotateRight", -1, 270},
      {Succeeded(), "RotateRight", -1, 0},
      {Succeeded(), "RotateRight", -1, 90},
      {Succeeded(), "RotateRight", -1, 180},
      {Failed(R::kNone), "MoveAhead", -1, 180},
      {Succeeded(), "Stop", -1, 180},
  };
}

TEST_F(PolicyTest, TheEmbertPresetRevisesOnlyByObstacleAndRecovery) {
  auto run = [&](const StepPolicy& p) {
    std::multiset<std::string> rules;
    PolicyState s = p.NewState(kPutAppleInSink, {"Pick up the apple.", "Put it in the sink.", "stop."});
    const std::map<std::string, float> probs = {
        {"MoveAhead", 0.2f}, {"RotateLeft", 0.1f}, {"RotateRight", 0.15f}, {"PickupObject", 0.12f}};
    for (const ScriptStep& step : Script()) {
      const Decision d =
          Run(p, s, step.outcome, Net(step.action, FrontOfEach(), step.object, probs), At(step.yaw));
      for (const Revision& r : d.revisions) rules.emplace(r.rule);
    }
    EXPECT_EQ(s.steps, static_cast<int>(Script().size()));
    return rules;
  };
  auto embert = Policy({}, "embert");
  const std::multiset<std::string> rules = run(*embert);
  for (const std::string& r : rules) EXPECT_TRUE(r == "obstacle" || r == "interaction_recovery") << r;
  EXPECT_GE(rules.count("obstacle"), 2u);
  EXPECT_GE(rules.count("interaction_recovery"), 2u);
  // the same session under "guided" meets its other rules
  auto guided = Policy({}, "guided");
  const std::multiset<std::string> all = run(*guided);
  EXPECT_GE(all.count("known_failure"), 1u);
  EXPECT_GE(all.size(), all.count("obstacle") + all.count("interaction_recovery") + 1);
  // and under "network", no rule
  auto network = Policy({}, "network");
  EXPECT_TRUE(run(*network).empty());
}

// ---------------------------------------------------------------- preconditions

TEST_F(PolicyTest, AFailureBeforeAnyStepIsAFailedPrecondition) {
  auto p = Policy({}, "embert");
  PolicyState s = p->NewState("Go.", {"one.", "stop."});
  absl::StatusOr<bool> needs = p->NeedsNetwork(s, Failed(FailureReason::kBlocked));
  ASSERT_FALSE(needs.ok());
  EXPECT_EQ(needs.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(needs.status().message(), HasSubstr("no step"));
  // a success before any step is no contradiction
  needs = p->NeedsNetwork(s, Succeeded());
  ASSERT_TRUE(needs.ok());
  EXPECT_TRUE(*needs);
}

TEST_F(PolicyTest, AFailureOfAnotherActionIsAFailedPrecondition) {
  auto p = Policy({}, "embert");
  PolicyState s = Started(*p, Net("PickupObject", FrontOfEach(), 0));
  const std::string before = s.Serialize();
  absl::StatusOr<bool> needs = p->NeedsNetwork(s, Failed(FailureReason::kBlocked, A("MoveAhead")));
  ASSERT_FALSE(needs.ok());
  EXPECT_EQ(needs.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(needs.status().message(), HasSubstr("MoveAhead"));
  EXPECT_THAT(needs.status().message(), HasSubstr("PickupObject"));
  // naming the session's own action is fine, and so is another controller's success
  needs = p->NeedsNetwork(s, Failed(FailureReason::kNotVisible, A("PickupObject")));
  ASSERT_TRUE(needs.ok());
  EXPECT_FALSE(*needs);
  needs = p->NeedsNetwork(s, Succeeded(A("MoveAhead")));
  ASSERT_TRUE(needs.ok());
  EXPECT_TRUE(*needs);
  EXPECT_EQ(s.Serialize(), before);  // NeedsNetwork changes nothing
}

TEST_F(PolicyTest, AnOutcomeActionOutOfRangeIsInvalid) {
  auto p = Policy({}, "embert");
  PolicyState s = Started(*p, Net("PickupObject", FrontOfEach(), 0));
  for (int action : {-2, config_.num_actions(), 1000}) {
    for (const Outcome& o : {Succeeded(action), Failed(FailureReason::kNotVisible, action)}) {
      absl::StatusOr<bool> needs = p->NeedsNetwork(s, o);
      ASSERT_FALSE(needs.ok()) << action;
      EXPECT_EQ(needs.status().code(), absl::StatusCode::kInvalidArgument) << action << " " << needs.status();
    }
  }
}

TEST_F(PolicyTest, AnotherControllersSuccessIsRecordedAsItsAction) {
  auto p = Policy({{"known_failure", "on"}});
  // the session turned, but the client reports a successful pickup (another controller acted):
  // the hand is full, so a put is no known failure
  const model::StepOutput turn = Net("RotateLeft", FrontOfEach(), -1, {{"RotateRight", 0.3f}});
  PolicyState s = Started(*p, turn);
  Decision d = Run(*p, s, Succeeded(A("PickupObject")), Net("PutObject", FrontOfEach(), 1), At(0));
  EXPECT_EQ(s.memory.holding(), true);
  EXPECT_EQ(s.memory.hand().held, -1);  // not the session's object: not known
  EXPECT_EQ(Name(d.action), "PutObject");
  EXPECT_TRUE(d.revisions.empty());
  // an unreported outcome forgets the hand
  d = Run(*p, s, First(), Net("PutObject", FrontOfEach(), 1), At(0));
  EXPECT_FALSE(s.memory.holding().has_value());
  EXPECT_TRUE(d.revisions.empty());
}

TEST_F(PolicyTest, FrontObjectProbIsTheSoftmaxOverTheFrontsRealDetections) {
  const model::StepOutput o =
      Net("PickupObject", Scene{{{{kApple, 1.0f}, {kSink, 2.0f}}, {{kApple, 9.0f}}, {}, {}}});
  const double e1 = std::exp(1.0), e2 = std::exp(2.0);
  EXPECT_NEAR(FrontObjectProb(config_, o.object_logits, 0), e1 / (e1 + e2), 1e-6);
  EXPECT_NEAR(FrontObjectProb(config_, o.object_logits, 1), e2 / (e1 + e2), 1e-6);
}

// ---------------------------------------------------------------- state

class PolicyStateTest : public PolicyTest {
 protected:
  // A "guided" session after Script()'s first `steps` steps.
  PolicyState After(const StepPolicy& p, size_t steps) {
    PolicyState s = p.NewState(kPutAppleInSink, {"Pick up the apple.", "Put it in the sink.", "stop."});
    const std::vector<ScriptStep> script = Script();
    for (size_t i = 0; i < steps; ++i) {
      const ScriptStep& step = script[i];
      Run(p, s, step.outcome, Net(step.action, FrontOfEach(), step.object, kTurnLeftMost), At(step.yaw));
    }
    return s;
  }
};

TEST_F(PolicyStateTest, AStateRoundTripsAndDecidesAsTheOriginal) {
  auto p = Policy({{"instruction_stall.steps", "4"}}, "guided");
  for (size_t split : {size_t{0}, size_t{3}, size_t{7}, size_t{9}}) {
    SCOPED_TRACE(split);
    PolicyState a = After(*p, split);
    const std::string bytes = a.Serialize();
    absl::StatusOr<PolicyState> parsed = PolicyState::Parse(bytes, config_);
    ASSERT_TRUE(parsed.ok()) << parsed.status();
    PolicyState b = std::move(*parsed);
    ExpectSameState(a, b);
    EXPECT_GT(b.bytes(), sizeof(PolicyState));
    // both go on alike
    const std::vector<ScriptStep> script = Script();
    for (size_t i = split; i < script.size(); ++i) {
      const ScriptStep& step = script[i];
      const model::StepOutput net = Net(step.action, FrontOfEach(), step.object, kTurnLeftMost);
      const Decision da = Run(*p, a, step.outcome, net, At(step.yaw));
      const bool needed = needed_;
      const Decision db = Run(*p, b, step.outcome, net, At(step.yaw));
      EXPECT_EQ(needed_, needed) << i;
      ExpectSameDecision(da, db);
    }
    ExpectSameState(a, b);
  }
}

TEST_F(PolicyStateTest, ParseRefusesTruncatedOrForeignBytes) {
  auto p = Policy({}, "guided");
  const std::string bytes = After(*p, 9).Serialize();
  for (size_t n = 0; n < bytes.size(); ++n) {
    absl::StatusOr<PolicyState> s = PolicyState::Parse(std::string_view(bytes).substr(0, n), config_);
    ASSERT_FALSE(s.ok()) << n;
    EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument) << n;
  }
  absl::StatusOr<PolicyState> s = PolicyState::Parse(bytes + '\0', config_);
  EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
  std::string magic = bytes;
  magic[0] = 'X';
  s = PolicyState::Parse(magic, config_);
  EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.status().message(), HasSubstr("magic"));
  std::string version = bytes;
  version[4] = 2;
  s = PolicyState::Parse(version, config_);
  EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.status().message(), HasSubstr("version"));
  // another model's sizes
  model::ModelConfig wider = config_;
  wider.objects_per_view = {5, 2, 2, 2};
  EXPECT_EQ(PolicyState::Parse(bytes, wider).status().code(), absl::StatusCode::kInvalidArgument);
  model::ModelConfig narrower = config_;
  narrower.hidden_size = 4;
  EXPECT_EQ(PolicyState::Parse(bytes, narrower).status().code(), absl::StatusCode::kInvalidArgument);
  // a fresh state round-trips too
  const PolicyState fresh = p->NewState("Go.", {"stop."});
  absl::StatusOr<PolicyState> f = PolicyState::Parse(fresh.Serialize(), config_);
  ASSERT_TRUE(f.ok()) << f.status();
  ExpectSameState(fresh, *f);
}

TEST_F(PolicyStateTest, ParseNeverCrashesOnFlippedBytes) {
  auto p = Policy({}, "guided");
  std::vector<std::string> originals;
  for (size_t steps : {size_t{1}, size_t{5}, size_t{9}}) originals.push_back(After(*p, steps).Serialize());
  std::mt19937_64 rng(7);
  int parsed = 0, refused = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::string bytes = originals[static_cast<size_t>(trial) % originals.size()];
    const int flips = 1 + static_cast<int>(rng() % 3);
    for (int f = 0; f < flips; ++f) {
      bytes[rng() % bytes.size()] ^= static_cast<char>(1 + rng() % 255);
    }
    absl::StatusOr<PolicyState> s = PolicyState::Parse(bytes, config_);
    if (!s.ok()) {
      EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
      ++refused;
      continue;
    }
    ++parsed;
    // a state Parse accepts can be stepped on, after a success or a failure
    for (const Outcome& o : {Succeeded(), Failed(FailureReason::kNotVisible)}) {
      PolicyState copy = *s;
      absl::StatusOr<bool> needs = p->NeedsNetwork(copy, o);
      if (!needs.ok()) continue;
      model::StepOutput net = Net("PickupObject", FrontOfEach(), 1, kTurnLeftMost);
      net.instruction_index = copy.instruction;
      Decision d;
      EXPECT_TRUE(p->Decide(copy, o, At(0), *needs ? &net : nullptr, &d).ok());
      EXPECT_GE(d.action, 0);
      EXPECT_LT(d.action, config_.num_actions());
    }
  }
  EXPECT_GT(refused, 0);
  std::printf("[flips] %d parsed, %d refused\n", parsed, refused);
}

}  // namespace
}  // namespace embert::policy
