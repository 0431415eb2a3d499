// Room kinds, splits and layout ids.
#include "embert/sim/procgen/room.h"

#include <string>

#include "gtest/gtest.h"

namespace embert::sim::procgen {
namespace {

TEST(Room, SplitNamesRoundTrip) {
  for (Split s : {Split::kTrain, Split::kValidSeen, Split::kValidUnseen}) {
    auto back = SplitFromName(SplitName(s));
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(*back, s);
  }
  auto bad = SplitFromName("valid");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(std::string(bad.status().message()).find("\"valid\""), std::string::npos);
}

TEST(Room, LayoutNamesRoundTrip) {
  for (int k = 0; k < kNumRoomKinds; ++k) {
    for (int i : {0, 7, kTrainLayouts - 1, kTrainLayouts, kTrainLayouts + kHeldOutLayouts - 1}) {
      const LayoutId id{static_cast<RoomKind>(k), i};
      auto back = LayoutFromName(LayoutName(id));
      ASSERT_TRUE(back.ok()) << LayoutName(id);
      EXPECT_EQ(*back, id);
    }
  }
  EXPECT_EQ(LayoutName({RoomKind::kBathroom, 17}), "ProcBathroom_017");
  EXPECT_FALSE(LayoutFromName("FloorPlan26").ok());
  EXPECT_FALSE(LayoutFromName("ProcKitchen_999").ok());
  EXPECT_FALSE(LayoutFromName("ProcKitchen_").ok());
}

TEST(Room, HeldOutLayoutsAreDisjointFromTrainLayouts) {
  for (int i = 0; i < kTrainLayouts + kHeldOutLayouts; ++i) {
    const LayoutId id{RoomKind::kKitchen, i};
    EXPECT_EQ(IsHeldOut(id), i >= kTrainLayouts);
    EXPECT_NE(SplitAllowsLayout(Split::kTrain, id), SplitAllowsLayout(Split::kValidUnseen, id));
    EXPECT_EQ(SplitAllowsLayout(Split::kTrain, id), SplitAllowsLayout(Split::kValidSeen, id));
  }
  EXPECT_FALSE(SplitAllowsLayout(Split::kTrain, {RoomKind::kKitchen, -1}));
  EXPECT_FALSE(SplitAllowsLayout(Split::kValidUnseen, {RoomKind::kKitchen, kTrainLayouts + kHeldOutLayouts}));
}

TEST(Room, MixSeedSeparatesNeighbours) {
  EXPECT_NE(MixSeed(1, 0), MixSeed(1, 1));
  EXPECT_NE(MixSeed(0, 1), MixSeed(1, 0));
  EXPECT_EQ(MixSeed(42, 7), MixSeed(42, 7));
}

}  // namespace
}  // namespace embert::sim::procgen
