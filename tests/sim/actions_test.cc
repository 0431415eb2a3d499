// One test per action rule and failure reason (DESIGN §4).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "embert/sim/world.h"
#include "test_scene.h"

namespace embert::sim {
namespace {

using testing::H;
using ::testing::HasSubstr;
using testing::KitchenScene;

class ActionsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto w = World::Create(KitchenScene());
    ASSERT_TRUE(w.ok()) << w.status();
    world_ = std::move(*w);
  }
  ActionResult Do(ActionType t, const std::string& id = "") {
    Action a;
    a.type = t;
    if (!id.empty()) a.object = H(*world_, id);
    return world_->Act(a);
  }
  const Object& O(const std::string& id) { return *world_->Get(H(*world_, id)); }
  std::unique_ptr<World> world_;
};

TEST_F(ActionsTest, MoveAheadAndBlocked) {
  EXPECT_TRUE(Do(ActionType::kMoveAhead).success);
  EXPECT_EQ(world_->agent().cell, (GridCell{2, 3}));
  const uint64_t before = world_->Hash();
  const ActionResult r = Do(ActionType::kMoveAhead);  // cell (2, 4) is under the counter
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.reason, FailureReason::kBlocked);
  EXPECT_EQ(world_->agent().cell, (GridCell{2, 3}));
  EXPECT_NE(world_->Hash(), before);  // only time moved
}

TEST_F(ActionsTest, FreeCells) {
  EXPECT_TRUE(world_->IsFree({2, 2}));
  EXPECT_TRUE(world_->IsFree({6, 0}));
  EXPECT_FALSE(world_->IsFree({2, 4}));      // under the counter
  EXPECT_FALSE(world_->IsFree({-1, 0}));     // the blocked margin
  EXPECT_FALSE(world_->IsFree({100, 100}));  // beyond it
}

TEST_F(ActionsTest, RotateInNinetyDegreeSteps) {
  EXPECT_TRUE(Do(ActionType::kRotateRight).success);
  EXPECT_EQ(world_->agent().yaw, 90);
  EXPECT_TRUE(Do(ActionType::kRotateLeft).success);
  EXPECT_TRUE(Do(ActionType::kRotateLeft).success);
  EXPECT_EQ(world_->agent().yaw, 270);
  EXPECT_TRUE(Do(ActionType::kMoveAhead).success);
  EXPECT_EQ(world_->agent().cell, (GridCell{1, 2}));
}

TEST_F(ActionsTest, HorizonLimits) {
  for (int h : {15, 0, -15, -30}) {
    EXPECT_TRUE(Do(ActionType::kLookUp).success);
    EXPECT_EQ(world_->agent().horizon, h);
  }
  EXPECT_EQ(Do(ActionType::kLookUp).reason, FailureReason::kHorizonLimit);
  for (int i = 0; i < 6; ++i) EXPECT_TRUE(Do(ActionType::kLookDown).success);
  EXPECT_EQ(world_->agent().horizon, 60);
  EXPECT_EQ(Do(ActionType::kLookDown).reason, FailureReason::kHorizonLimit);
  EXPECT_EQ(world_->agent().horizon, 60);
}

TEST_F(ActionsTest, PickupAndHandRules) {
  EXPECT_EQ(Do(ActionType::kPutObject, "CounterTop").reason, FailureReason::kHandEmpty);
  EXPECT_EQ(Do(ActionType::kPickupObject, "CounterTop").reason, FailureReason::kNotPickupable);
  ASSERT_TRUE(Do(ActionType::kPickupObject, "Apple").success);
  EXPECT_EQ(world_->held(), H(*world_, "Apple"));
  EXPECT_TRUE(O("Apple").held);
  EXPECT_EQ(O("Apple").parent, kNoObject);
  EXPECT_EQ(Do(ActionType::kPickupObject, "Knife").reason, FailureReason::kHandFull);
  // the held object cannot be a target
  EXPECT_EQ(Do(ActionType::kOpenObject, "Apple").reason, FailureReason::kNotVisible);
}

TEST_F(ActionsTest, PutRules) {
  ASSERT_TRUE(Do(ActionType::kPickupObject, "Apple").success);
  EXPECT_EQ(Do(ActionType::kPutObject, "Microwave").reason, FailureReason::kReceptacleClosed);
  EXPECT_EQ(Do(ActionType::kPutObject, "CoffeeMachine").reason, FailureReason::kClassNotAllowed);
  EXPECT_EQ(Do(ActionType::kPutObject, "Knife").reason, FailureReason::kNotReceptacle);
  ASSERT_TRUE(Do(ActionType::kOpenObject, "Microwave").success);
  const ActionResult r = Do(ActionType::kPutObject, "Microwave");
  ASSERT_TRUE(r.success) << r.message;
  EXPECT_EQ(O("Apple").parent, H(*world_, "Microwave"));
  EXPECT_EQ(world_->held(), kNoObject);
  EXPECT_TRUE(world_->IsInside(H(*world_, "Apple"), H(*world_, "Microwave")));
}

TEST_F(ActionsTest, ReceptacleCapacity) {
  // a cup holds three utensils
  for (const char* id : {"Knife", "Fork", "Spoon"}) {
    ASSERT_TRUE(Do(ActionType::kPickupObject, id).success) << id;
    ASSERT_TRUE(Do(ActionType::kPutObject, "Cup").success) << id;
  }
  ASSERT_TRUE(Do(ActionType::kPickupObject, "Pen").success);
  const ActionResult r = Do(ActionType::kPutObject, "Cup");
  EXPECT_EQ(r.reason, FailureReason::kReceptacleFull);
  EXPECT_THAT(r.message, HasSubstr("full"));
  EXPECT_EQ(world_->held(), H(*world_, "Pen"));
}

TEST_F(ActionsTest, OpenCloseRules) {
  EXPECT_EQ(Do(ActionType::kOpenObject, "Apple").reason, FailureReason::kNotOpenable);
  EXPECT_EQ(Do(ActionType::kCloseObject, "Microwave").reason, FailureReason::kAlreadyClosed);
  EXPECT_TRUE(Do(ActionType::kOpenObject, "Microwave").success);
  EXPECT_TRUE(O("Microwave").open);
  EXPECT_EQ(Do(ActionType::kOpenObject, "Microwave").reason, FailureReason::kAlreadyOpen);
  EXPECT_TRUE(Do(ActionType::kCloseObject, "Microwave").success);
  EXPECT_FALSE(O("Microwave").open);
}

TEST_F(ActionsTest, ClosedReceptacleHidesItsContents) {
  const ObjectHandle mug = H(*world_, "Mug");
  EXPECT_TRUE(world_->IsEnclosed(mug));
  const ActionResult r = Do(ActionType::kPickupObject, "Mug");
  EXPECT_EQ(r.reason, FailureReason::kNotVisible);
  EXPECT_THAT(r.message, HasSubstr("closed receptacle"));
  ASSERT_TRUE(Do(ActionType::kOpenObject, "Cabinet").success);
  EXPECT_TRUE(world_->IsVisible(mug));
  EXPECT_TRUE(Do(ActionType::kPickupObject, "Mug").success);
}

TEST_F(ActionsTest, ToggleRules) {
  EXPECT_EQ(Do(ActionType::kToggleObjectOn, "Apple").reason, FailureReason::kNotToggleable);
  EXPECT_EQ(Do(ActionType::kToggleObjectOff, "Microwave").reason, FailureReason::kAlreadyOff);
  EXPECT_TRUE(Do(ActionType::kToggleObjectOn, "Microwave").success);
  EXPECT_TRUE(O("Microwave").toggled);
  EXPECT_EQ(Do(ActionType::kToggleObjectOn, "Microwave").reason, FailureReason::kAlreadyOn);
}

TEST_F(ActionsTest, SliceNeedsAKnifeAndMakesPieces) {
  EXPECT_EQ(Do(ActionType::kSliceObject, "Knife").reason, FailureReason::kNotSliceable);
  EXPECT_EQ(Do(ActionType::kSliceObject, "Apple").reason, FailureReason::kNoKnife);
  ASSERT_TRUE(Do(ActionType::kPickupObject, "Fork").success);
  EXPECT_EQ(Do(ActionType::kSliceObject, "Apple").reason, FailureReason::kNoKnife);
  ASSERT_TRUE(Do(ActionType::kPutObject, "CounterTop").success);
  ASSERT_TRUE(Do(ActionType::kPickupObject, "Knife").success);
  const ObjectHandle apple = H(*world_, "Apple");
  ASSERT_TRUE(Do(ActionType::kSliceObject, "Apple").success);
  EXPECT_TRUE(world_->Get(apple)->removed);
  int pieces = 0;
  for (const Object& o : world_->objects()) {
    if (o.cls == ObjectClass::kAppleSliced) {
      ++pieces;
      EXPECT_TRUE(o.sliced);
      EXPECT_EQ(o.parent, H(*world_, "CounterTop"));
    }
  }
  EXPECT_EQ(pieces, SliceCount(ObjectClass::kApple));
  EXPECT_NE(world_->FindById("Apple|AppleSliced_1"), kNoObject);
  Action a{ActionType::kPickupObject, apple};
  EXPECT_EQ(world_->Act(a).reason, FailureReason::kUnknownObject);
}

TEST_F(ActionsTest, VisibilityRules) {
  // behind the agent: outside the frustum
  EXPECT_THAT(world_->WhyNotVisible(H(*world_, "Fridge")), HasSubstr("field of view"));
  ASSERT_TRUE(Do(ActionType::kRotateRight).success);
  ASSERT_TRUE(Do(ActionType::kRotateRight).success);
  EXPECT_TRUE(world_->IsVisible(H(*world_, "Fridge")));
  // the Statue stands behind the Fridge
  EXPECT_THAT(world_->WhyNotVisible(H(*world_, "Statue")), HasSubstr("blocked by Fridge"));
  // the lamp is 1.3 m away: visible; from one cell further it is too far
  ASSERT_TRUE(Do(ActionType::kRotateLeft).success);
  EXPECT_TRUE(world_->IsVisible(H(*world_, "DeskLamp")));
  ASSERT_TRUE(Do(ActionType::kRotateLeft).success);
  ASSERT_TRUE(Do(ActionType::kRotateLeft).success);
  ASSERT_TRUE(Do(ActionType::kMoveAhead).success);
  ASSERT_TRUE(Do(ActionType::kMoveAhead).success);
  ASSERT_TRUE(Do(ActionType::kRotateLeft).success);
  ASSERT_TRUE(Do(ActionType::kRotateLeft).success);
  EXPECT_THAT(world_->WhyNotVisible(H(*world_, "DeskLamp")), HasSubstr("too far"));
  EXPECT_EQ(Do(ActionType::kToggleObjectOn, "DeskLamp").reason, FailureReason::kNotVisible);
}

TEST_F(ActionsTest, InteractionByMask) {
  InstanceMap inst;
  inst.handles.assign(kFrameWidth * kFrameHeight, kNoObject);
  const ObjectHandle apple = H(*world_, "Apple"), knife = H(*world_, "Knife");
  for (int i = 0; i < 1000; ++i) inst.handles[i] = apple;
  for (int i = 1000; i < 1500; ++i) inst.handles[i] = knife;
  PixelMask mask;
  mask.bits.assign(kFrameWidth * kFrameHeight, 0);
  for (int i = 900; i < 1500; ++i) mask.bits[i] = 1;
  Action a;
  a.type = ActionType::kPickupObject;
  a.instances = &inst;
  a.mask = &mask;
  const ActionResult r = world_->Act(a);
  ASSERT_TRUE(r.success) << r.message;
  EXPECT_EQ(r.target, knife);  // IoU 500/600 beats 100/1500
  // the held knife is excluded now, so the same mask picks the apple
  const ActionResult again = world_->Act(a);
  EXPECT_EQ(again.target, apple);
  EXPECT_EQ(again.reason, FailureReason::kHandFull);
  PixelMask empty;
  empty.bits.assign(kFrameWidth * kFrameHeight, 0);
  empty.bits[50000] = 1;
  a.mask = &empty;
  EXPECT_EQ(world_->Act(a).reason, FailureReason::kNoObjectUnderMask);
  Action none{ActionType::kOpenObject};
  EXPECT_EQ(world_->Act(none).reason, FailureReason::kNoTarget);
}

TEST_F(ActionsTest, NamesRoundTrip) {
  for (int i = 0; i < kNumActionTypes; ++i) {
    const auto t = static_cast<ActionType>(i);
    auto back = ActionFromName(ActionName(t));
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(*back, t);
  }
  EXPECT_EQ(*ActionFromName("MoveAhead_25"), ActionType::kMoveAhead);
  EXPECT_EQ(*ActionFromName("LookDown_15"), ActionType::kLookDown);
  EXPECT_FALSE(ActionFromName("Jump").ok());
  EXPECT_STREQ(FailureName(FailureReason::kHandFull), "hand_full");
}

TEST(SceneSpecTest, ValidateNamesTheField) {
  SceneSpec s = KitchenScene();
  EXPECT_TRUE(s.Validate().ok());
  SceneSpec dup = s;
  dup.objects[1].id = dup.objects[0].id;
  EXPECT_THAT(std::string(dup.Validate().message()), HasSubstr("duplicate"));
  SceneSpec parent = s;
  parent.objects[1].parent_id = "Nowhere";
  EXPECT_THAT(std::string(parent.Validate().message()), HasSubstr("parent_id \"Nowhere\""));
  SceneSpec notrecep = s;
  notrecep.objects[1].parent_id = "Knife";
  EXPECT_THAT(std::string(notrecep.Validate().message()), HasSubstr("not a receptacle"));
  SceneSpec cycle = s;
  cycle.objects[4].parent_id = "Cup";   // Bowl in Cup
  cycle.objects[5].parent_id = "Bowl";  // Cup in Bowl
  EXPECT_THAT(std::string(cycle.Validate().message()), HasSubstr("cycle"));
  SceneSpec start = s;
  start.agent.cell = {9, 9};
  EXPECT_THAT(std::string(start.Validate().message()), HasSubstr("agent.cell"));
  SceneSpec horizon = s;
  horizon.agent.horizon = 75;
  EXPECT_THAT(std::string(horizon.Validate().message()), HasSubstr("agent.horizon"));
  SceneSpec open = s;
  open.objects[1].open = true;
  EXPECT_THAT(std::string(open.Validate().message()), HasSubstr("not openable"));
  EXPECT_FALSE(World::Create(open).ok());
}

}  // namespace
}  // namespace embert::sim
