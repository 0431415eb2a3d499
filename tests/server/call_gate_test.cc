// rpc::CallGate, the first phase of both daemons' shutdown: after Refuse()
// new calls are turned away, and AwaitIdle waits for every call admitted
// until its reply is sent (OnDone). gRPC calls OnDone on a served call; here
// the test calls it.
#include <atomic>
#include <thread>

#include "absl/synchronization/notification.h"
#include "absl/time/clock.h"
#include "embert/rpc/server_support.h"
#include "gtest/gtest.h"

namespace embert::rpc {
namespace {

TEST(CallGateTest, AwaitIdleWaitsForEveryAdmittedCallUntilItsReplyIsSent) {
  CallGate gate("embertd");
  absl::Status admitted;
  grpc::ServerUnaryReactor* a = gate.Open(&admitted);
  EXPECT_TRUE(admitted.ok()) << admitted;
  grpc::ServerUnaryReactor* b = gate.Open(&admitted);
  EXPECT_TRUE(admitted.ok()) << admitted;
  EXPECT_EQ(gate.in_flight(), 2);

  // two calls in flight: the wait gives up at its deadline
  gate.Refuse();
  absl::Time t0 = absl::Now();
  EXPECT_FALSE(gate.AwaitIdle(t0 + absl::Milliseconds(20)));
  EXPECT_GE(absl::Now() - t0, absl::Milliseconds(19));  // absl::Now and the kernel's clock differ a little

  // a refused call is not counted, so a client that keeps calling cannot hold the wait up
  grpc::ServerUnaryReactor* late = gate.Open(&admitted);
  EXPECT_EQ(admitted.code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(admitted.message(), "embertd is shutting down and takes no new calls");
  EXPECT_EQ(gate.in_flight(), 2);
  late->OnDone();
  EXPECT_EQ(gate.in_flight(), 2);

  absl::Notification started, idle;
  bool all_answered = false;
  std::thread waiter([&] {
    started.Notify();
    all_answered = gate.AwaitIdle(absl::Now() + absl::Seconds(30));
    idle.Notify();
  });
  started.WaitForNotification();
  a->OnDone();
  EXPECT_FALSE(idle.WaitForNotificationWithTimeout(absl::Milliseconds(20)));  // b is still open
  b->OnDone();
  EXPECT_TRUE(idle.WaitForNotificationWithTimeout(absl::Seconds(10)));
  waiter.join();
  EXPECT_TRUE(all_answered);
  EXPECT_EQ(gate.in_flight(), 0);
  gate.Refuse();  // idempotent
  EXPECT_TRUE(gate.AwaitIdle(absl::Now()));
}

// after the drain the gate keeps turning calls away until none has come for the quiet time
TEST(CallGateTest, AwaitQuietWaitsUntilNoCallHasBeenRefusedForAWhile) {
  CallGate gate("embert-sim");
  gate.Refuse();
  absl::Time t0 = absl::Now();
  EXPECT_TRUE(gate.AwaitQuiet(absl::Milliseconds(30), t0 + absl::Seconds(10)));
  EXPECT_GE(absl::Now() - t0, absl::Milliseconds(25));  // counted from Refuse()
  std::atomic<bool> stop{false};
  std::thread caller([&] {
    while (!stop) {
      absl::Status refused;
      gate.Open(&refused)->OnDone();
      absl::SleepFor(absl::Milliseconds(5));
    }
  });
  while (gate.refused() == 0) absl::SleepFor(absl::Milliseconds(1));
  t0 = absl::Now();
  EXPECT_FALSE(gate.AwaitQuiet(absl::Milliseconds(30), t0 + absl::Milliseconds(100)));  // never quiet
  EXPECT_GE(absl::Now() - t0, absl::Milliseconds(95));
  stop = true;
  caller.join();
  EXPECT_GT(gate.refused(), 5);
  EXPECT_TRUE(gate.AwaitQuiet(absl::Milliseconds(30), absl::Now() + absl::Seconds(10)));
  EXPECT_EQ(gate.in_flight(), 0);
}

TEST(CallGateTest, ToGrpcStatusKeepsCodeAndMessage) {
  grpc::Status s = ToGrpcStatus(absl::UnavailableError("embert-sim is shutting down"));
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_EQ(s.error_message(), "embert-sim is shutting down");
  EXPECT_TRUE(ToGrpcStatus(absl::OkStatus()).ok());
}

}  // namespace
}  // namespace embert::rpc
