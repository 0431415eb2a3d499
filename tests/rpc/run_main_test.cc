// RunMain turns off abseil's Mutex deadlock detection, which Debian's abseil
// (built without NDEBUG) runs on every lock: without RunMain a lock-order
// inversion aborts the process, through it the program runs on.
#include <gtest/gtest.h>

#include <cstdlib>

#include "absl/synchronization/mutex.h"
#include "embert/rpc/command_line.h"

namespace embert::rpc {
namespace {

// takes two mutexes in one order, then in the other: a potential deadlock
// (never a real one here, on one thread)
int LockInBothOrders(int, char**) {
  absl::Mutex a;
  absl::Mutex b;
  {
    absl::MutexLock la(&a);
    absl::MutexLock lb(&b);
  }
  {
    absl::MutexLock lb(&b);
    absl::MutexLock la(&a);
  }
  return 7;
}

TEST(RunMainDeathTest, WithoutRunMainThisAbseilAbortsOnALockOrderInversion) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_DEATH(std::exit(LockInBothOrders(0, nullptr)), "Potential Mutex deadlock");
}

TEST(RunMainDeathTest, ThroughRunMainTheDetectionIsOffAndTheBodysCodeIsReturned) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(std::exit(RunMain("test", LockInBothOrders, 0, nullptr)), ::testing::ExitedWithCode(7), "");
}

}  // namespace
}  // namespace embert::rpc
