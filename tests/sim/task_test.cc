// Goal conditions per task type and ALFRED's metrics on hand-computed examples.
#include "embert/sim/task.h"

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "embert/sim/episode.h"
#include "test_scene.h"

namespace embert::sim {
namespace {

using testing::H;
using C = ObjectClass;

class GoalTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto w = World::Create(testing::KitchenScene());
    ASSERT_TRUE(w.ok()) << w.status();
    world_ = std::move(*w);
  }
  void Do(ActionType t, const std::string& id = "") {
    Action a;
    a.type = t;
    if (!id.empty()) a.object = H(*world_, id);
    const ActionResult r = world_->Act(a);
    ASSERT_TRUE(r.success) << ActionName(t) << " " << id << ": " << r.message;
  }
  GoalStatus Goal(TaskSpec t) {
    EXPECT_TRUE(t.Validate().ok()) << t.Validate();
    return EvaluateGoal(t, *world_);
  }
  std::unique_ptr<World> world_;
};

TaskSpec Task(TaskType type, C object, C parent, bool sliced = false) {
  TaskSpec t;
  t.type = type;
  t.object = object;
  t.parent = parent;
  t.sliced = sliced;
  return t;
}

TEST_F(GoalTest, PickAndPlaceSimple) {
  const TaskSpec t = Task(TaskType::kPickAndPlaceSimple, C::kApple, C::kMicrowave);
  EXPECT_EQ(Goal(t).met, 0);
  EXPECT_EQ(Goal(t).total, 1);
  Do(ActionType::kPickupObject, "Apple");
  Do(ActionType::kOpenObject, "Microwave");
  Do(ActionType::kPutObject, "Microwave");
  EXPECT_TRUE(Goal(t).success());
}

TEST_F(GoalTest, ClassesMatchExactly) {
  // a Potato in the bowl is not a Pot in the bowl (ALFRED's substring match would say it is)
  Do(ActionType::kPickupObject, "Potato");
  Do(ActionType::kPutObject, "Bowl");
  EXPECT_EQ(Goal(Task(TaskType::kPickAndPlaceSimple, C::kPot, C::kBowl)).met, 0);
  EXPECT_EQ(Goal(Task(TaskType::kPickAndPlaceSimple, C::kPotato, C::kBowl)).met, 1);
}

TEST_F(GoalTest, SlicedVariantAddsOneCondition) {
  const TaskSpec t = Task(TaskType::kPickAndPlaceSimple, C::kApple, C::kBowl, true);
  EXPECT_EQ(Goal(t).total, 2);
  EXPECT_EQ(Goal(t).met, 0);
  Do(ActionType::kPickupObject, "Knife");
  Do(ActionType::kSliceObject, "Apple");
  EXPECT_EQ(Goal(t).met, 1);
  Do(ActionType::kPutObject, "CounterTop");
  Do(ActionType::kPickupObject, "Apple|AppleSliced_1");
  Do(ActionType::kPutObject, "Bowl");
  EXPECT_TRUE(Goal(t).success());
}

TEST_F(GoalTest, PickTwoCountsUpToTwoInOneReceptacle) {
  const TaskSpec t = Task(TaskType::kPickTwoObjAndPlace, C::kPotato, C::kBowl, true);
  EXPECT_EQ(Goal(t).total, 3);
  Do(ActionType::kPickupObject, "Knife");
  Do(ActionType::kSliceObject, "Potato");
  Do(ActionType::kPutObject, "CounterTop");
  EXPECT_EQ(Goal(t).met, 1);
  Do(ActionType::kPickupObject, "Potato|PotatoSliced_0");
  Do(ActionType::kPutObject, "Bowl");
  EXPECT_EQ(Goal(t).met, 2);
  Do(ActionType::kPickupObject, "Potato|PotatoSliced_1");
  Do(ActionType::kPutObject, "Bowl");
  EXPECT_EQ(Goal(t).met, 3);
}

TEST_F(GoalTest, LookAtObjInLight) {
  TaskSpec t = Task(TaskType::kLookAtObjInLight, C::kApple, C::kNone);
  t.toggle = C::kDeskLamp;
  EXPECT_EQ(Goal(t).total, 2);
  Do(ActionType::kPickupObject, "Apple");
  EXPECT_EQ(Goal(t).met, 1);
  Do(ActionType::kRotateRight);
  Do(ActionType::kToggleObjectOn, "DeskLamp");
  EXPECT_TRUE(Goal(t).success());
  Do(ActionType::kRotateLeft);  // the lit lamp must be in view
  EXPECT_EQ(Goal(t).met, 1);
}

TEST_F(GoalTest, HeatThenPlace) {
  const TaskSpec t = Task(TaskType::kPickHeatThenPlaceInRecep, C::kApple, C::kCounterTop);
  EXPECT_EQ(Goal(t).total, 3);
  EXPECT_EQ(Goal(t).met, 1);  // an apple is on the counter already
  Do(ActionType::kPickupObject, "Apple");
  EXPECT_EQ(Goal(t).met, 0);
  Do(ActionType::kOpenObject, "Microwave");
  Do(ActionType::kPutObject, "Microwave");
  Do(ActionType::kCloseObject, "Microwave");
  Do(ActionType::kToggleObjectOn, "Microwave");
  Do(ActionType::kToggleObjectOff, "Microwave");
  EXPECT_EQ(Goal(t).met, 1);  // heated, not in place
  Do(ActionType::kOpenObject, "Microwave");
  Do(ActionType::kPickupObject, "Apple");
  Do(ActionType::kPutObject, "CounterTop");
  EXPECT_TRUE(Goal(t).success());
}

TEST_F(GoalTest, CleanAndCoolThenPlace) {
  const TaskSpec clean = Task(TaskType::kPickCleanThenPlaceInRecep, C::kApple, C::kBowl);
  const TaskSpec cool = Task(TaskType::kPickCoolThenPlaceInRecep, C::kApple, C::kBowl);
  Do(ActionType::kPickupObject, "Apple");
  Do(ActionType::kRotateLeft);
  Do(ActionType::kPutObject, "SinkBasin");
  Do(ActionType::kToggleObjectOn, "Faucet");
  Do(ActionType::kToggleObjectOff, "Faucet");
  Do(ActionType::kPickupObject, "Apple");
  Do(ActionType::kRotateRight);
  EXPECT_EQ(Goal(clean).met, 1);
  Do(ActionType::kPutObject, "Bowl");
  EXPECT_EQ(Goal(clean).met, 3);
  EXPECT_EQ(Goal(cool).met, 1);
}

TEST_F(GoalTest, MovableReceptacle) {
  TaskSpec t = Task(TaskType::kPickAndPlaceWithMovableRecep, C::kApple, C::kSinkBasin);
  t.mrecep = C::kBowl;
  EXPECT_EQ(Goal(t).total, 3);
  Do(ActionType::kPickupObject, "Apple");
  Do(ActionType::kPutObject, "Bowl");
  EXPECT_EQ(Goal(t).met, 1);
  Do(ActionType::kPickupObject, "Bowl");  // carries the apple
  Do(ActionType::kRotateLeft);
  Do(ActionType::kPutObject, "SinkBasin");
  EXPECT_TRUE(Goal(t).success());
}

TEST(TaskSpecTest, ValidateAndNames) {
  TaskSpec t = Task(TaskType::kLookAtObjInLight, C::kApple, C::kNone);
  EXPECT_FALSE(t.Validate().ok());  // no toggle
  TaskSpec s = Task(TaskType::kPickAndPlaceSimple, C::kMug, C::kSinkBasin, true);
  EXPECT_FALSE(s.Validate().ok());  // a mug cannot be sliced
  for (int i = 0; i < kNumTaskTypes; ++i) {
    auto back = TaskTypeFromName(TaskTypeName(static_cast<TaskType>(i)));
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(static_cast<int>(*back), i);
  }
  EXPECT_FALSE(TaskTypeFromName("pick_three").ok());
}

TEST(MetricsTest, AlfredAggregates) {
  // success, met/total, path length t, expert length L*
  const std::vector<EpisodeMetrics> eps = {{true, 1, 1, 10, 10}, {false, 1, 3, 20, 10}, {true, 3, 3, 40, 20}};
  const AggregateMetrics a = Aggregate(eps);
  EXPECT_EQ(a.episodes, 3);
  EXPECT_DOUBLE_EQ(a.success_rate, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(a.gc_rate, 5.0 / 7.0);
  // PLW-SR = (1*1*10 + 0 + 1*(20/40)*20) / 40
  EXPECT_DOUBLE_EQ(a.plw_sr, 0.5);
  // PLW-GC = (1*10 + (1/3)*1*10... with min(1, 10/20) = 0.5 for the second) / 40
  EXPECT_NEAR(a.plw_gc, (10.0 + (1.0 / 3.0) * 0.5 * 10.0 + 0.5 * 20.0) / 40.0, 1e-12);
  EXPECT_EQ(Aggregate({}).episodes, 0);
}

TEST(EpisodeTest, LimitsAndStop) {
  TaskSpec t = Task(TaskType::kPickAndPlaceSimple, C::kApple, C::kBowl);
  EpisodeOptions o;
  o.max_failures = 10;
  auto e = Episode::Create(testing::KitchenScene(), t, o);
  ASSERT_TRUE(e.ok()) << e.status();
  for (int i = 0; i < 9; ++i) EXPECT_FALSE((*e)->Step({ActionType::kLookDown}).done) << i;
  // horizon 60 reached after 2 steps; 7 failures so far
  EXPECT_EQ((*e)->failures(), 7);
  EXPECT_FALSE((*e)->Step({ActionType::kLookDown}).done);
  EXPECT_FALSE((*e)->Step({ActionType::kLookDown}).done);
  EXPECT_TRUE((*e)->Step({ActionType::kLookDown}).done);  // the 10th failure
  EXPECT_EQ((*e)->steps(), 12);
  EXPECT_EQ((*e)->Step({ActionType::kRotateLeft}).result.reason, FailureReason::kEpisodeOver);
  EXPECT_EQ((*e)->steps(), 12);

  o.max_steps = 5;
  auto s = Episode::Create(testing::KitchenScene(), t, o);
  ASSERT_TRUE(s.ok());
  for (int i = 0; i < 4; ++i) EXPECT_FALSE((*s)->Step({ActionType::kRotateLeft}).done);
  EXPECT_TRUE((*s)->Step({ActionType::kRotateLeft}).done);

  auto stop = Episode::Create(testing::KitchenScene(), t, o);
  ASSERT_TRUE(stop.ok());
  (*stop)->Step({ActionType::kRotateLeft});
  EXPECT_TRUE((*stop)->Step({ActionType::kStop}).done);
  EXPECT_EQ((*stop)->steps(), 1);  // Stop is not a step
  EXPECT_EQ((*stop)->Metrics().path_length, 1);
}

}  // namespace
}  // namespace embert::sim
