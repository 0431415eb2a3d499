#include "embert/sim/object_class.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

namespace embert::sim {
namespace {

TEST(ObjectClassTest, NamesRoundTrip) {
  std::set<std::string> names;
  for (int i = 1; i < kNumObjectClasses; ++i) {
    const auto c = static_cast<ObjectClass>(i);
    auto back = ClassFromName(ClassName(c));
    ASSERT_TRUE(back.ok()) << ClassName(c);
    EXPECT_EQ(*back, c);
    EXPECT_TRUE(names.insert(ClassName(c)).second) << "duplicate " << ClassName(c);
    for (float e : ClassInfo(c).extents) EXPECT_GT(e, 0.0f) << ClassName(c);
  }
  EXPECT_FALSE(ClassFromName("Potat").ok());
  EXPECT_FALSE(ClassFromName("apple").ok());
  EXPECT_STREQ(ClassName(ObjectClass::kNone), "");
}

TEST(ObjectClassTest, AlfredProperties) {
  EXPECT_TRUE(HasFlags(ObjectClass::kBowl, kPickupable | kReceptacle | kMovableReceptacle));
  EXPECT_TRUE(HasFlags(ObjectClass::kFridge, kReceptacle | kOpenable));
  EXPECT_FALSE(HasFlags(ObjectClass::kFridge, kPickupable));
  EXPECT_TRUE(HasFlags(ObjectClass::kMicrowave, kOpenable | kToggleable));
  EXPECT_TRUE(HasFlags(ObjectClass::kDeskLamp, kToggleable | kLightSource));
  EXPECT_TRUE(HasFlags(ObjectClass::kKnife, kSlicingTool));
  EXPECT_TRUE(HasFlags(ObjectClass::kButterKnife, kSlicingTool));
  EXPECT_FALSE(HasFlags(ObjectClass::kFork, kSlicingTool));
  EXPECT_TRUE(HasFlags(ObjectClass::kPotato, kSliceable | kHeatable | kCoolable | kCleanable));
  EXPECT_FALSE(HasFlags(ObjectClass::kBread, kCleanable));
  EXPECT_TRUE(HasFlags(ObjectClass::kWineBottle, kCoolable));
  EXPECT_FALSE(HasFlags(ObjectClass::kWineBottle, kHeatable));
  EXPECT_FALSE(HasFlags(ObjectClass::kNone, 0));
}

TEST(ObjectClassTest, SlicesHaveTheirOwnClass) {
  EXPECT_EQ(SliceClassOf(ObjectClass::kApple), ObjectClass::kAppleSliced);
  EXPECT_EQ(SliceClassOf(ObjectClass::kBread), ObjectClass::kBreadSliced);
  EXPECT_EQ(SliceClassOf(ObjectClass::kMug), ObjectClass::kNone);
  for (int i = 1; i < kNumObjectClasses; ++i) {
    const auto c = static_cast<ObjectClass>(i);
    EXPECT_EQ(HasFlags(c, kSliceable), SliceClassOf(c) != ObjectClass::kNone) << ClassName(c);
    EXPECT_EQ(HasFlags(c, kSliceable), SliceCount(c) > 0) << ClassName(c);
  }
}

TEST(ObjectClassTest, ReceptacleRules) {
  EXPECT_TRUE(CanContain(ObjectClass::kMicrowave, ObjectClass::kApple));
  EXPECT_TRUE(CanContain(ObjectClass::kCoffeeMachine, ObjectClass::kMug));
  EXPECT_FALSE(CanContain(ObjectClass::kCoffeeMachine, ObjectClass::kApple));
  EXPECT_TRUE(CanContain(ObjectClass::kStoveBurner, ObjectClass::kPan));
  EXPECT_FALSE(CanContain(ObjectClass::kStoveBurner, ObjectClass::kBook));
  EXPECT_TRUE(CanContain(ObjectClass::kSinkBasin, ObjectClass::kPotatoSliced));
  EXPECT_FALSE(CanContain(ObjectClass::kMug, ObjectClass::kMug));
  // not a receptacle, or not pickupable
  EXPECT_FALSE(CanContain(ObjectClass::kApple, ObjectClass::kKnife));
  EXPECT_FALSE(CanContain(ObjectClass::kCounterTop, ObjectClass::kFridge));
  // every receptacle class accepts something
  for (int i = 1; i < kNumObjectClasses; ++i) {
    const auto r = static_cast<ObjectClass>(i);
    if (!HasFlags(r, kReceptacle)) continue;
    bool any = false;
    for (int j = 1; j < kNumObjectClasses; ++j) any |= CanContain(r, static_cast<ObjectClass>(j));
    EXPECT_TRUE(any) << ClassName(r);
  }
}

}  // namespace
}  // namespace embert::sim
