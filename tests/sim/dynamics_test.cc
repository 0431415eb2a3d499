// CVODE dynamics against the closed form, event timing, and the appliances.
#include "embert/sim/dynamics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>

#include "embert/sim/world.h"
#include "test_scene.h"

namespace embert::sim {
namespace {

using testing::H;

TEST(DynamicsTest, MatchesClosedForm) {
  auto d = Dynamics::Create({ThermalBody{20.0, 0.0}}, 0.0);
  ASSERT_TRUE(d.ok()) << d.status();
  const Environment mw{100.0, 0.4, 0.0};
  for (int i = 1; i <= 8; ++i) {
    ASSERT_TRUE((*d)->Advance(0.5, {mw}, nullptr).ok());
    const double want = Dynamics::ClosedFormTemperature(20.0, mw, 0.5 * i);
    EXPECT_NEAR((*d)->body(0).temperature, want, 1e-4) << "t=" << 0.5 * i;  // rel_tol 1e-7
  }
}

TEST(DynamicsTest, EventsFireAtTheCrossingTime) {
  ThermalBody b{20.0, 1.0};
  auto d = Dynamics::Create({b, b}, 10.0);
  ASSERT_TRUE(d.ok());
  const Environment heat{100.0, 0.4, 0.0}, wash{20.0, 0.0, 0.8};
  std::vector<DynamicsEvent> events;
  ASSERT_TRUE((*d)->Advance(5.0, {heat, wash}, &events).ok());
  // T(t) = 100 - 80 exp(-0.4 t) reaches 60 at ln(2)/0.4; d(t) = exp(-0.8 t) reaches 0.1 at ln(10)/0.8
  ASSERT_EQ(events.size(), 2u);
  bool saw_heat = false, saw_clean = false;
  for (const DynamicsEvent& e : events) {
    if (e.kind == DynamicsEvent::kHeated) {
      saw_heat = true;
      EXPECT_EQ(e.body, 0);
      EXPECT_NEAR(e.time, 10.0 + std::log(2.0) / 0.4, 1e-4);
    }
    if (e.kind == DynamicsEvent::kCleaned) {
      saw_clean = true;
      EXPECT_EQ(e.body, 1);
      EXPECT_NEAR(e.time, 10.0 + std::log(10.0) / wash.wash_rate, 1e-4);
    }
  }
  EXPECT_TRUE(saw_heat && saw_clean);
  EXPECT_TRUE((*d)->body(0).heated);
  EXPECT_FALSE((*d)->body(0).cooled);
  EXPECT_TRUE((*d)->body(1).clean);
  // cooling back below the threshold does not unset the latch
  ASSERT_TRUE((*d)->Advance(5.0, {Environment{20.0, 0.4, 0.0}, wash}, &events).ok());
  EXPECT_TRUE((*d)->body(0).heated);
  EXPECT_LT((*d)->body(0).temperature, 60.0);
}

TEST(DynamicsTest, ShortExposureDoesNotCross) {
  auto d = Dynamics::Create({ThermalBody{20.0, 0.0}}, 0.0);
  ASSERT_TRUE(d.ok());
  const Environment fridge{4.0, 0.4, 0.0};
  ASSERT_TRUE((*d)->Advance(2.0, {fridge}, nullptr).ok());  // 4 + 16 e^-0.8 = 11.2 > 8
  EXPECT_FALSE((*d)->body(0).cooled);
  ASSERT_TRUE((*d)->Advance(2.0, {fridge}, nullptr).ok());  // 4 + 16 e^-1.6 = 7.2 < 8
  EXPECT_TRUE((*d)->body(0).cooled);
  EXPECT_NEAR((*d)->body(0).temperature, 4.0 + 16.0 * std::exp(-1.6), 1e-4);
}

TEST(DynamicsTest, RejectsMismatchedEnvironments) {
  auto d = Dynamics::Create({ThermalBody{}}, 0.0);
  ASSERT_TRUE(d.ok());
  EXPECT_FALSE((*d)->Advance(1.0, {}, nullptr).ok());
}

class ApplianceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto w = World::Create(testing::KitchenScene());
    ASSERT_TRUE(w.ok()) << w.status();
    world_ = std::move(*w);
  }
  bool Do(ActionType t, const std::string& id = "") {
    Action a;
    a.type = t;
    if (!id.empty()) a.object = H(*world_, id);
    const ActionResult r = world_->Act(a);
    EXPECT_TRUE(r.success) << ActionName(t) << " " << id << ": " << r.message;
    return r.success;
  }
  const Object& O(const std::string& id) { return *world_->Get(H(*world_, id)); }
  std::unique_ptr<World> world_;
};

TEST_F(ApplianceTest, MicrowaveHeatsOnlyWhenClosedAndOn) {
  Do(ActionType::kPickupObject, "Apple");
  Do(ActionType::kOpenObject, "Microwave");
  Do(ActionType::kPutObject, "Microwave");
  Do(ActionType::kToggleObjectOn, "Microwave");  // open and on: no heating
  EXPECT_FALSE(O("Apple").heated);
  EXPECT_NEAR(O("Apple").temperature, 20.0, 1e-9);
  Do(ActionType::kCloseObject, "Microwave");  // closed and on: one step heats
  EXPECT_TRUE(O("Apple").heated);
  EXPECT_GT(O("Apple").temperature, 80.0);
  Do(ActionType::kToggleObjectOff, "Microwave");
  const double t = O("Apple").temperature;
  Do(ActionType::kLookUp);
  EXPECT_LT(O("Apple").temperature, t);  // relaxes towards the room
  EXPECT_TRUE(O("Apple").heated);
}

TEST_F(ApplianceTest, FridgeCoolsWhenClosed) {
  Do(ActionType::kPickupObject, "Apple");
  Do(ActionType::kRotateRight);
  Do(ActionType::kRotateRight);
  Do(ActionType::kOpenObject, "Fridge");
  Do(ActionType::kPutObject, "Fridge");
  EXPECT_FALSE(O("Apple").cooled);
  Do(ActionType::kCloseObject, "Fridge");
  EXPECT_TRUE(O("Apple").cooled);
  EXPECT_LT(O("Apple").temperature, kColdThreshold);
}

TEST_F(ApplianceTest, FaucetWashesWhatIsInTheBasin) {
  Do(ActionType::kPickupObject, "Apple");
  EXPECT_TRUE(O("Apple").dirty());
  Do(ActionType::kRotateLeft);
  Do(ActionType::kPutObject, "SinkBasin");
  EXPECT_FALSE(O("Apple").clean);
  Do(ActionType::kToggleObjectOn, "Faucet");
  EXPECT_TRUE(O("Apple").clean);
  EXPECT_FALSE(O("Apple").dirty());
  EXPECT_FALSE(O("Knife").clean);  // not in the basin
}

}  // namespace
}  // namespace embert::sim
