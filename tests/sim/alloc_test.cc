// The per-action path does not allocate (STYLE: no allocation in the hot
// loop): navigation and look steps, with the dynamics running, after warm-up.
// Its own executable, since it replaces the global operator new.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "embert/sim/world.h"
#include "test_scene.h"

namespace {
std::atomic<long> g_allocations{0};
}  // namespace

void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace embert::sim {
namespace {

using testing::H;

TEST(AllocationTest, NavigationStepsDoNotAllocate) {
  auto w = World::Create(testing::KitchenScene());
  ASSERT_TRUE(w.ok());
  World& world = **w;
  // heat the apple so CVODE integrates on every later step
  for (auto [t, id] : {std::pair{ActionType::kPickupObject, "Apple"},
                       {ActionType::kOpenObject, "Microwave"},
                       {ActionType::kPutObject, "Microwave"},
                       {ActionType::kCloseObject, "Microwave"},
                       {ActionType::kToggleObjectOn, "Microwave"}}) {
    ASSERT_TRUE(world.Act({t, H(world, id)}).success) << id;
  }
  // a loop that leaves and returns to the start cell; every step succeeds
  // (failure messages are strings and may allocate)
  const ActionType script[] = {ActionType::kRotateLeft,  ActionType::kMoveAhead, ActionType::kRotateRight,
                               ActionType::kRotateRight, ActionType::kMoveAhead, ActionType::kRotateLeft,
                               ActionType::kLookUp,      ActionType::kLookDown};
  for (ActionType t : script) ASSERT_TRUE(world.Act({t}).success);  // warm-up
  const long before = g_allocations.load();
  int failed = 0;
  for (int i = 0; i < 50; ++i) {
    for (ActionType t : script) failed += !world.Act({t}).success;
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_EQ(failed, 0);
  EXPECT_TRUE(world.Get(H(world, "Apple"))->heated);
}

}  // namespace
}  // namespace embert::sim
