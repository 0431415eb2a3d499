// The corrective expert on ALFRED valid_seen episodes: on the plan it is the
// plan; pushed off it by random moves, following it still reaches the goal;
// an interaction off the plan ends its answers with a reason.
#include "embert/sim/corrective_expert.h"

#include <gtest/gtest.h>

#include <memory>
#include <random>
#include <string>

#include "embert/sim/alfred.h"
#include "embert/sim/episode.h"
#include "embert/sim/world.h"

namespace embert::sim {
namespace {

class CorrectiveExpertTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto source = AlfredSource::Create(EMBERT_ALFRED_DIR, "valid_seen");
    ASSERT_TRUE(source.ok()) << source.status();
    source_ = std::move(*source).release();
  }
  static void TearDownTestSuite() {
    delete source_;
    source_ = nullptr;
  }

  // a fresh episode of valid_seen trajectory i and its corrective expert
  void Load(int i) {
    auto ep = source_->Load(i);
    ASSERT_TRUE(ep.ok()) << ep.status();
    task_ = *ep;
    EpisodeOptions options;
    options.expert_length = static_cast<int>(task_.expert.size());
    options.max_failures = 1 << 20;  // the tests' pushes and probes fail freely
    auto episode = Episode::Create(task_.scene, task_.task, options);
    ASSERT_TRUE(episode.ok()) << episode.status();
    episode_ = std::move(*episode);
    auto expert = CorrectiveExpert::Create(task_);
    ASSERT_TRUE(expert.ok()) << expert.status();
    expert_ = std::move(*expert);
  }

  // carries out `type` (on the label's target for the plan's interactions) and tells the expert
  StepOutcome Carry(ActionType type, const std::string& target_id) {
    Action a;
    a.type = type;
    if (IsInteraction(type)) a.object = episode_->world().FindById(target_id);
    const AgentPose before = episode_->world().agent();
    StepOutcome o = episode_->Step(a);
    expert_->Observe(before, type, target_id, o.result.success, episode_->world().agent());
    return o;
  }

  static AlfredSource* source_;
  ReplayEpisode task_;
  std::unique_ptr<Episode> episode_;
  std::unique_ptr<CorrectiveExpert> expert_;
};

AlfredSource* CorrectiveExpertTest::source_ = nullptr;

TEST_F(CorrectiveExpertTest, OnThePlanItIsThePlan) {
  Load(0);
  ASSERT_EQ(expert_->first_failure(), "");
  for (size_t i = 0; i < task_.expert.size(); ++i) {
    auto label = expert_->Next(episode_->world().agent());
    ASSERT_TRUE(label.ok()) << label.status();
    EXPECT_TRUE(label->on_plan);
    EXPECT_EQ(label->plan_index, static_cast<int>(i));
    EXPECT_EQ(label->step.type, task_.expert[i].type) << "step " << i;
    EXPECT_EQ(label->step.target_id, task_.expert[i].target_id);
    EXPECT_EQ(label->step.subgoal, task_.expert[i].subgoal);
    ASSERT_TRUE(Carry(label->step.type, label->step.target_id).result.success) << "step " << i;
  }
  auto stop = expert_->Next(episode_->world().agent());
  ASSERT_TRUE(stop.ok());
  EXPECT_EQ(stop->step.type, ActionType::kStop);
  EXPECT_TRUE(stop->on_plan);
  EXPECT_EQ(stop->plan_index, expert_->plan_length());
  EXPECT_EQ(stop->step.subgoal, task_.expert.back().subgoal + 1);  // the "stop." instruction
  EXPECT_TRUE(episode_->Goal().success());
}

// Random navigation pushes the agent off the plan at a third of the steps; following the
// expert's labels the rest of the time still meets the goal, and its steps back are
// navigation steps that name no target.
TEST_F(CorrectiveExpertTest, PushedOffByRandomMovesItStillLeadsToTheGoal) {
  std::mt19937 rng(7);
  const ActionType moves[] = {ActionType::kMoveAhead, ActionType::kRotateLeft, ActionType::kRotateRight,
                              ActionType::kLookUp, ActionType::kLookDown};
  int episodes = 0, back_steps = 0;
  for (int i = 0; i < 251 && episodes < 6; i += 41) {
    Load(i);
    if (!expert_->first_failure().empty()) continue;  // the plan itself fails here
    ++episodes;
    int pushes = 0;
    for (int t = 0; t < 600; ++t) {
      if (pushes < 15 && rng() % 3 == 0) {
        ++pushes;
        Carry(moves[rng() % 5], "");
        continue;
      }
      auto label = expert_->Next(episode_->world().agent());
      ASSERT_TRUE(label.ok()) << task_.name << " step " << t << ": " << label.status();
      if (label->step.type == ActionType::kStop) break;
      if (!label->on_plan) {
        ++back_steps;
        EXPECT_TRUE(IsNavigation(label->step.type));
        EXPECT_EQ(label->step.target_id, "");
      }
      Carry(label->step.type, label->step.target_id);
    }
    EXPECT_TRUE(episode_->Goal().success()) << task_.name << " after " << pushes << " pushes";
    EXPECT_EQ(expert_->plan_index(), expert_->plan_length()) << task_.name;
  }
  EXPECT_GE(episodes, 5);
  EXPECT_GT(back_steps, 20);  // the pushes were felt
}

// At the plan's first interaction a failed interaction changes nothing and the answer stays;
// one that succeeds on an object the plan does not name leaves the plan's world, and the
// expert then says why instead of answering.
TEST_F(CorrectiveExpertTest, AnInteractionOffThePlanEndsItsAnswers) {
  int tried = 0;
  for (int e = 0; e < 251; e += 10) {
    Load(e);
    size_t i = 0;
    while (i < task_.expert.size() && !IsInteraction(task_.expert[i].type)) {
      Carry(task_.expert[i].type, "");
      ++i;
    }
    ASSERT_LT(i, task_.expert.size()) << task_.name << " has no interaction";
    const ExpertStep& step = task_.expert[i];
    if (step.type != ActionType::kPickupObject) continue;
    ++tried;
    ASSERT_FALSE(Carry(ActionType::kSliceObject, step.target_id).result.success);  // no knife in hand
    // the plan's own action failing on another object (a receptacle that cannot be picked up)
    // does not move the plan on either: the answer is still its step
    std::string fixed;
    for (const Object& o : episode_->world().objects()) {
      if (!o.Is(kPickupable) && o.Is(kReceptacle)) fixed = o.id;
    }
    ASSERT_FALSE(Carry(ActionType::kPickupObject, fixed).result.success);
    auto still = expert_->Next(episode_->world().agent());
    ASSERT_TRUE(still.ok()) << still.status();
    EXPECT_TRUE(still->on_plan);
    EXPECT_EQ(still->plan_index, static_cast<int>(i));
    EXPECT_EQ(still->step.type, ActionType::kPickupObject);
    EXPECT_EQ(still->step.target_id, step.target_id);
    std::string other;
    for (const Object& o : episode_->world().objects()) {
      if (o.id == step.target_id) continue;
      Action a;
      a.type = ActionType::kPickupObject;
      a.object = o.handle;
      const AgentPose before = episode_->world().agent();
      if (episode_->Step(a).result.success) {
        other = o.id;
        expert_->Observe(before, a.type, o.id, true, episode_->world().agent());
        break;
      }
    }
    if (other.empty()) continue;  // nothing else in reach here
    auto gone = expert_->Next(episode_->world().agent());
    EXPECT_EQ(gone.status().code(), absl::StatusCode::kFailedPrecondition);
    EXPECT_NE(gone.status().message().find("PickupObject on \"" + other + "\""), std::string::npos)
        << gone.status();
    EXPECT_NE(gone.status().message().find("plan's step " + std::to_string(i) + " is PickupObject"),
              std::string::npos)
        << gone.status();
    return;
  }
  FAIL() << "no episode of " << tried << " with a pickup first had a second object in reach";
}

}  // namespace
}  // namespace embert::sim
