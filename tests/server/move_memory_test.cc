#include "embert/server/move_memory.h"

#include <cmath>
#include <limits>

#include "gtest/gtest.h"

namespace embert::server {
namespace {

TEST(MoveMemoryTest, HeadingIsTheNearestQuarterTurn) {
  EXPECT_EQ(MoveMemory::HeadingOf(0), 0);
  EXPECT_EQ(MoveMemory::HeadingOf(90), 1);
  EXPECT_EQ(MoveMemory::HeadingOf(180), 2);
  EXPECT_EQ(MoveMemory::HeadingOf(270), 3);
  EXPECT_EQ(MoveMemory::HeadingOf(360), 0);
  EXPECT_EQ(MoveMemory::HeadingOf(-90), 3);
  EXPECT_EQ(MoveMemory::HeadingOf(-450), 3);
  EXPECT_EQ(MoveMemory::HeadingOf(89.4f), 1);
  EXPECT_EQ(MoveMemory::HeadingOf(719.9f), 0);
  EXPECT_EQ(MoveMemory::HeadingOf(std::numeric_limits<float>::quiet_NaN()), 0);
}

TEST(MoveMemoryTest, ARefusedCellIsBlockedFromWhereItWasRefused) {
  MoveMemory m;
  EXPECT_FALSE(m.IsKnownBlocked(0));
  m.RecordMoveAhead(0, /*succeeded=*/false);
  EXPECT_TRUE(m.IsKnownBlocked(0));
  EXPECT_TRUE(m.IsKnownBlocked(360));
  EXPECT_FALSE(m.IsKnownBlocked(90));
  EXPECT_FALSE(m.IsKnownBlocked(180));
  EXPECT_FALSE(m.IsKnownBlocked(270));
  EXPECT_EQ(m.blocked_cells(), 1);
  // refused twice: still one cell
  m.RecordMoveAhead(0, false);
  EXPECT_EQ(m.blocked_cells(), 1);
}

TEST(MoveMemoryTest, DeadReckoningFindsTheCellFromAnotherSide) {
  // blocked straight ahead (north); walk round it: east, north, north, then
  // face west and south: the blocked cell is ahead only when it is adjacent
  MoveMemory m;
  m.RecordMoveAhead(0, false);  // (0, 1) blocked
  m.RecordMoveAhead(90, true);  // at (1, 0)
  EXPECT_FALSE(m.IsKnownBlocked(0));
  m.RecordMoveAhead(0, true);          // at (1, 1)
  EXPECT_TRUE(m.IsKnownBlocked(270));  // west of here is (0, 1)
  EXPECT_FALSE(m.IsKnownBlocked(0));
  m.RecordMoveAhead(0, true);  // at (1, 2)
  EXPECT_FALSE(m.IsKnownBlocked(270));
  m.RecordMoveAhead(270, true);        // at (0, 2)
  EXPECT_TRUE(m.IsKnownBlocked(180));  // south of here is (0, 1)
  // a refused move leaves the agent where it was
  m.RecordMoveAhead(270, false);  // (-1, 2) blocked
  EXPECT_TRUE(m.IsKnownBlocked(180));
  EXPECT_TRUE(m.IsKnownBlocked(270));
  EXPECT_EQ(m.blocked_cells(), 2);
}

TEST(MoveMemoryTest, ForgetStartsOverWithNothingKnown) {
  MoveMemory m;
  m.RecordMoveAhead(90, false);
  m.RecordMoveAhead(0, true);
  ASSERT_EQ(m.blocked_cells(), 1);
  const size_t grown = m.bytes();
  EXPECT_GE(grown, sizeof(MoveMemory));
  m.Forget();
  EXPECT_EQ(m.blocked_cells(), 0);
  for (float yaw : {0.0f, 90.0f, 180.0f, 270.0f}) EXPECT_FALSE(m.IsKnownBlocked(yaw)) << yaw;
  // the origin is the current cell again: a refusal east of here is new
  m.RecordMoveAhead(90, false);
  EXPECT_TRUE(m.IsKnownBlocked(90));
}

}  // namespace
}  // namespace embert::server
