#include "embert/policy/outcome_memory.h"

#include <limits>

#include "gtest/gtest.h"

namespace embert::policy {
namespace {

TEST(OutcomeMemoryTest, HeadingIsTheNearestQuarterTurn) {
  EXPECT_EQ(OutcomeMemory::HeadingOf(0), 0);
  EXPECT_EQ(OutcomeMemory::HeadingOf(90), 1);
  EXPECT_EQ(OutcomeMemory::HeadingOf(180), 2);
  EXPECT_EQ(OutcomeMemory::HeadingOf(270), 3);
  EXPECT_EQ(OutcomeMemory::HeadingOf(360), 0);
  EXPECT_EQ(OutcomeMemory::HeadingOf(-90), 3);
  EXPECT_EQ(OutcomeMemory::HeadingOf(-450), 3);
  EXPECT_EQ(OutcomeMemory::HeadingOf(89.4f), 1);
  EXPECT_EQ(OutcomeMemory::HeadingOf(719.9f), 0);
  EXPECT_EQ(OutcomeMemory::HeadingOf(std::numeric_limits<float>::quiet_NaN()), 0);
}

// a MoveAhead facing `yaw`, with its outcome
void Move(OutcomeMemory* m, float yaw, bool succeeded) {
  m->Record("MoveAhead", yaw, 30, succeeded, succeeded ? "" : "blocked");
}
bool Blocked(const OutcomeMemory& m, float yaw) { return m.KnownFailure("MoveAhead", yaw, 30) == "blocked"; }

TEST(OutcomeMemoryTest, ARefusedCellIsBlockedFromWhereItWasRefused) {
  OutcomeMemory m;
  EXPECT_FALSE(Blocked(m, 0));
  Move(&m, 0, false);
  EXPECT_TRUE(Blocked(m, 0));
  EXPECT_TRUE(Blocked(m, 360));
  EXPECT_FALSE(Blocked(m, 90));
  EXPECT_FALSE(Blocked(m, 180));
  EXPECT_FALSE(Blocked(m, 270));
  EXPECT_EQ(m.blocked_cells(), 1);
  Move(&m, 0, false);  // refused twice: still one cell
  EXPECT_EQ(m.blocked_cells(), 1);
  // turns and other actions do not move the agent
  m.Record("RotateLeft", 0, 30, true, "");
  m.Record("PickupObject", 270, 30, false, "not_visible");
  EXPECT_TRUE(Blocked(m, 0));
}

TEST(OutcomeMemoryTest, DeadReckoningFindsTheCellFromAnotherSide) {
  // blocked straight ahead (north); walk round it: east, north, north, then
  // face west and south: the blocked cell is ahead only when it is adjacent
  OutcomeMemory m;
  Move(&m, 0, false);  // (0, 1) blocked
  Move(&m, 90, true);  // at (1, 0)
  EXPECT_FALSE(Blocked(m, 0));
  Move(&m, 0, true);             // at (1, 1)
  EXPECT_TRUE(Blocked(m, 270));  // west of here is (0, 1)
  EXPECT_FALSE(Blocked(m, 0));
  Move(&m, 0, true);  // at (1, 2)
  EXPECT_FALSE(Blocked(m, 270));
  Move(&m, 270, true);           // at (0, 2)
  EXPECT_TRUE(Blocked(m, 180));  // south of here is (0, 1)
  // a refused move leaves the agent where it was
  Move(&m, 270, false);  // (-1, 2) blocked
  EXPECT_TRUE(Blocked(m, 180));
  EXPECT_TRUE(Blocked(m, 270));
  EXPECT_EQ(m.blocked_cells(), 2);
  // a MoveAhead refused for another reason (the episode's end) marks nothing
  Move(&m, 0, true);  // at (0, 3)
  m.Record("MoveAhead", 0, 30, false, "episode_over");
  EXPECT_FALSE(Blocked(m, 0));
}

TEST(OutcomeMemoryTest, TheHandFollowsPickupsAndPuts) {
  OutcomeMemory m;  // a session starts empty-handed
  EXPECT_EQ(m.KnownFailure("PutObject", 0, 30), "hand_empty");
  EXPECT_EQ(m.KnownFailure("PickupObject", 0, 30), "");
  m.Record("PickupObject", 0, 30, false, "not_pickupable");  // still empty
  EXPECT_EQ(m.KnownFailure("PutObject", 0, 30), "hand_empty");
  m.Record("PickupObject", 0, 30, true, "");
  EXPECT_EQ(m.KnownFailure("PutObject", 0, 30), "");
  EXPECT_EQ(m.KnownFailure("PickupObject", 0, 30), "hand_full");
  m.Record("PutObject", 0, 30, false, "not_visible");  // still holding
  EXPECT_EQ(m.KnownFailure("PickupObject", 0, 30), "hand_full");
  m.Record("PutObject", 0, 30, true, "");
  EXPECT_EQ(m.KnownFailure("PutObject", 0, 30), "hand_empty");
  // the simulator's own word: a full hand
  m.Record("PickupObject", 0, 30, false, "hand_full");
  EXPECT_EQ(m.KnownFailure("PickupObject", 0, 30), "hand_full");
  m.Record("PutObject", 0, 30, false, "hand_empty");
  EXPECT_EQ(m.KnownFailure("PutObject", 0, 30), "hand_empty");
  for (const char* a : {"OpenObject", "SliceObject", "ToggleObjectOn", "Stop", "RotateLeft"}) {
    EXPECT_EQ(m.KnownFailure(a, 0, 30), "") << a;
  }
}

TEST(OutcomeMemoryTest, TheHandKnowsWhatItHoldsAndWhereItPutItLast) {
  constexpr int kApple = 3, kFridge = 7, kTable = 9;
  OutcomeMemory m;
  EXPECT_EQ(m.hand().held, -1);
  m.Record("PickupObject", 0, 30, false, "not_visible", kApple);  // not taken
  EXPECT_EQ(m.hand().held, -1);
  m.Record("PickupObject", 0, 30, true, "", kApple);
  EXPECT_EQ(m.hand().held, kApple);
  EXPECT_EQ(m.hand().put, -1);
  m.Record("OpenObject", 0, 30, true, "", kFridge);
  m.Record("PutObject", 0, 30, true, "", kFridge);
  EXPECT_EQ(m.hand().held, -1);
  EXPECT_EQ(m.hand().put, kApple);
  EXPECT_EQ(m.hand().put_into, kFridge);
  EXPECT_FALSE(m.hand().put_into_closed);
  m.Record("CloseObject", 0, 30, true, "", kTable);  // another receptacle
  EXPECT_FALSE(m.hand().put_into_closed);
  m.Record("CloseObject", 0, 30, false, "not_visible", kFridge);
  EXPECT_FALSE(m.hand().put_into_closed);
  m.Record("CloseObject", 0, 30, true, "", kFridge);
  EXPECT_TRUE(m.hand().put_into_closed);
  m.Record("OpenObject", 0, 30, false, "already_open", kFridge);  // the simulator says it is open
  EXPECT_FALSE(m.hand().put_into_closed);
  m.Record("CloseObject", 0, 30, true, "", kFridge);
  m.Record("OpenObject", 0, 30, true, "", kFridge);
  EXPECT_FALSE(m.hand().put_into_closed);
  m.Record("PickupObject", 0, 30, true, "", kApple);  // taken back
  EXPECT_EQ(m.hand().held, kApple);
  EXPECT_EQ(m.hand().put, -1);
  EXPECT_EQ(m.hand().put_into, -1);
  m.Record("PutObject", 0, 30, true, "");  // into a receptacle of no known class
  EXPECT_EQ(m.hand().put, kApple);
  EXPECT_EQ(m.hand().put_into, -1);
  m.Forget();
  EXPECT_FALSE(m.holding().has_value());
  EXPECT_EQ(m.hand().put, -1);
}

TEST(OutcomeMemoryTest, ThePutsAndTheLampOutlastPickupsAndForget) {
  constexpr int kApple = 3, kMug = 5, kTable = 9, kLamp = 11;
  OutcomeMemory m;
  EXPECT_EQ(m.puts()[0], OutcomeMemory::Put{});
  EXPECT_FALSE(m.lit());
  m.Record("PickupObject", 0, 30, true, "", kApple);
  m.Record("PutObject", 0, 30, false, "receptacle_full", kMug);  // not put
  EXPECT_EQ(m.puts()[0], OutcomeMemory::Put{});
  EXPECT_FALSE(m.AtLastPut(0));
  m.Record("PutObject", 0, 30, true, "", kMug);
  EXPECT_TRUE(m.AtLastPut(0));
  EXPECT_FALSE(m.AtLastPut(90));  // facing elsewhere
  m.Record("PickupObject", 0, 30, true, "", kMug);
  EXPECT_EQ(m.hand().put, -1);  // the hand forgets the put, the puts do not
  EXPECT_EQ(m.puts()[0], (OutcomeMemory::Put{kApple, kMug}));
  m.Record("MoveAhead", 0, 30, true, "");
  EXPECT_FALSE(m.AtLastPut(0));  // a cell on
  m.Record("PutObject", 0, 30, true, "", kTable);
  EXPECT_TRUE(m.AtLastPut(0));
  EXPECT_EQ(m.puts()[0], (OutcomeMemory::Put{kMug, kTable}));
  EXPECT_EQ(m.puts()[1], (OutcomeMemory::Put{kApple, kMug}));
  m.Record("ToggleObjectOn", 0, 30, false, "not_visible", kLamp);
  EXPECT_FALSE(m.lit());
  m.Record("ToggleObjectOn", 0, 30, false, "already_on", kLamp);  // lit before: it is on
  EXPECT_TRUE(m.lit());
  OutcomeMemory kept;
  ASSERT_TRUE(OutcomeMemory::Parse(m.Serialize(), &kept));
  EXPECT_TRUE(kept.AtLastPut(0));
  m.Forget();
  EXPECT_FALSE(m.AtLastPut(0));  // a new origin: the put's cell is not known
  EXPECT_TRUE(m.lit());
  EXPECT_EQ(m.puts()[1], (OutcomeMemory::Put{kApple, kMug}));

  // both survive the byte form; bytes written before they existed read as none
  OutcomeMemory back;
  ASSERT_TRUE(OutcomeMemory::Parse(m.Serialize(), &back));
  EXPECT_EQ(back.puts(), m.puts());
  EXPECT_TRUE(back.lit());
  const std::string bytes = m.Serialize();
  constexpr size_t kTrailer = 2 * 2 * sizeof(int32_t) + 1 + 1 + 3 * sizeof(int32_t);
  ASSERT_TRUE(OutcomeMemory::Parse(std::string_view(bytes).substr(0, bytes.size() - kTrailer), &back));
  EXPECT_EQ(back.puts()[0], OutcomeMemory::Put{});
  EXPECT_FALSE(back.lit());
  EXPECT_FALSE(OutcomeMemory::Parse(std::string_view(bytes).substr(0, bytes.size() - 1), &back));
}

TEST(OutcomeMemoryTest, TheCameraLimitsHoldFromWhereALookWasRefused) {
  OutcomeMemory m;
  EXPECT_EQ(m.KnownFailure("LookDown", 0, 60), "");
  m.Record("LookDown", 0, 60, false, "horizon_limit");
  EXPECT_EQ(m.KnownFailure("LookDown", 0, 60), "horizon_limit");
  EXPECT_EQ(m.KnownFailure("LookDown", 90, 75), "horizon_limit");
  EXPECT_EQ(m.KnownFailure("LookDown", 0, 45), "");
  EXPECT_EQ(m.KnownFailure("LookUp", 0, 60), "");
  m.Record("LookUp", 0, -30, false, "horizon_limit");
  EXPECT_EQ(m.KnownFailure("LookUp", 0, -30), "horizon_limit");
  EXPECT_EQ(m.KnownFailure("LookUp", 0, -15), "");
  // a successful look teaches nothing
  m.Record("LookDown", 0, 0, true, "");
  EXPECT_EQ(m.KnownFailure("LookDown", 0, 15), "");
}

TEST(OutcomeMemoryTest, ForgetDropsThePositionAndTheHandNotTheCamera) {
  OutcomeMemory m;
  Move(&m, 90, false);
  Move(&m, 0, true);
  m.Record("LookDown", 0, 60, false, "horizon_limit");
  ASSERT_EQ(m.blocked_cells(), 1);
  EXPECT_GE(m.bytes(), sizeof(OutcomeMemory));
  m.Forget();
  EXPECT_EQ(m.blocked_cells(), 0);
  for (float yaw : {0.0f, 90.0f, 180.0f, 270.0f}) EXPECT_FALSE(Blocked(m, yaw)) << yaw;
  EXPECT_EQ(m.KnownFailure("PutObject", 0, 30), "");  // the hand is unknown
  EXPECT_EQ(m.KnownFailure("PickupObject", 0, 30), "");
  EXPECT_EQ(m.KnownFailure("LookDown", 0, 60), "horizon_limit");
  // the origin is the current cell again: a refusal east of here is new
  Move(&m, 90, false);
  EXPECT_TRUE(Blocked(m, 90));
}

TEST(OutcomeMemoryTest, ArrivalsCountComingBackNotStandingStill) {
  OutcomeMemory m;
  m.Arrive(0);  // the first state
  EXPECT_EQ(m.ArrivalsHere(0), 1);
  m.Arrive(0);  // an interaction or a look: still there
  EXPECT_EQ(m.ArrivalsHere(0), 1);
  EXPECT_EQ(m.ArrivalsHere(90), 0);
  // a full turn in place comes back to heading 0
  for (float yaw : {90.0f, 180.0f, 270.0f, 360.0f}) {
    m.Record("RotateRight", yaw - 90, 30, true, "");
    m.Arrive(yaw);
  }
  EXPECT_EQ(m.ArrivalsHere(0), 2);
  EXPECT_EQ(m.ArrivalsHere(90), 1);
  // out and back: the cell north, then home facing south, then north again
  Move(&m, 0, true);
  m.Arrive(0);
  m.Record("RotateRight", 0, 30, true, "");
  m.Arrive(180);  // the heading is the panorama's: a half-turn reads as one arrival
  Move(&m, 180, true);
  m.Arrive(180);
  m.Record("RotateLeft", 180, 30, true, "");
  m.Arrive(0);
  EXPECT_EQ(m.ArrivalsHere(0), 3);
  EXPECT_EQ(m.ArrivalsHere(180), 2);  // in the full turn and coming home
}

TEST(OutcomeMemoryTest, WearSaysHowWornTheWayEachMoveOpensIs) {
  // home (0, 0) facing north; (0, 1) north visited twice, (1, 0) east blocked
  using Wear = OutcomeMemory::Wear;
  OutcomeMemory m;
  m.Arrive(0);
  for (int k = 0; k < 2; ++k) {
    Move(&m, 0, true);
    m.Arrive(0);
    Move(&m, 180, true);
    m.Arrive(180);
  }
  Move(&m, 90, false);
  m.Arrive(0);
  ASSERT_EQ(m.ArrivalsHere(0), 2);  // at the start and now
  ASSERT_EQ(m.ArrivalsHere(180), 2);
  // into (0, 1), twice reached facing north, then facing (0, 2), never seen
  EXPECT_EQ(m.WearAfter("MoveAhead", 0), (Wear{false, 2, 0}));
  // facing west (-1, 0): never there, never facing it
  EXPECT_EQ(m.WearAfter("RotateLeft", 0), (Wear{false, 0, 0}));
  // facing east: the blocked cell
  EXPECT_EQ(m.WearAfter("RotateRight", 0), (Wear{true, 0, 0}));
  EXPECT_EQ(m.WearAfter("MoveAhead", 90), std::nullopt);
  // from east back to north: home facing north, facing (0, 1)
  EXPECT_EQ(m.WearAfter("RotateLeft", 90), (Wear{false, 2, 2}));
  EXPECT_EQ(m.WearAfter("RotateLeft", 270), (Wear{false, 2, 0}));  // to south
  EXPECT_EQ(m.WearAfter("LookDown", 0), std::nullopt);
  EXPECT_EQ(m.WearAfter("PickupObject", 0), std::nullopt);
  // facing a blocked cell weighs more than any count
  EXPECT_LT(*m.WearAfter("RotateLeft", 90), *m.WearAfter("RotateRight", 0));
  // Forget starts the counts over
  m.Forget();
  EXPECT_EQ(m.ArrivalsHere(0), 0);
  EXPECT_EQ(m.WearAfter("MoveAhead", 0), (Wear{false, 0, 0}));
  EXPECT_EQ(m.WearAfter("RotateRight", 0), (Wear{false, 0, 0}));
}

}  // namespace
}  // namespace embert::policy
