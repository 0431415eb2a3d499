// rpc::CallGate, the first phase of both daemons' shutdown: Drain waits for
// every call taken until its reply is sent (OnDone) and turns new ones away.
// gRPC calls OnDone on a served call; here the test calls it.
#include <thread>

#include "absl/synchronization/notification.h"
#include "absl/time/clock.h"
#include "embert/rpc/server_support.h"
#include "gtest/gtest.h"

namespace embert::rpc {
namespace {

TEST(CallGateTest, DrainWaitsForEveryCallTakenUntilItsReplyIsSent) {
  CallGate gate("embertd");
  absl::Status admitted;
  grpc::ServerUnaryReactor* a = gate.Open(&admitted);
  EXPECT_TRUE(admitted.ok()) << admitted;
  grpc::ServerUnaryReactor* b = gate.Open(&admitted);
  EXPECT_TRUE(admitted.ok()) << admitted;
  EXPECT_EQ(gate.in_flight(), 2);

  // two calls in flight: a drain with a deadline gives up at it
  absl::Time t0 = absl::Now();
  EXPECT_FALSE(gate.Drain(t0 + absl::Milliseconds(20)));
  EXPECT_GE(absl::Now() - t0, absl::Milliseconds(20));

  // draining turns a new call away, and that refusal is itself a call in flight
  grpc::ServerUnaryReactor* late = gate.Open(&admitted);
  EXPECT_EQ(admitted.code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(admitted.message(), "embertd is shutting down and takes no new calls");
  EXPECT_EQ(gate.in_flight(), 3);

  absl::Notification drained;
  bool all_answered = false;
  std::thread drainer([&] {
    all_answered = gate.Drain(absl::Now() + absl::Seconds(30));
    drained.Notify();
  });
  a->OnDone();
  late->OnDone();
  EXPECT_FALSE(drained.WaitForNotificationWithTimeout(absl::Milliseconds(20)));
  b->OnDone();
  EXPECT_TRUE(drained.WaitForNotificationWithTimeout(absl::Seconds(10)));
  drainer.join();
  EXPECT_TRUE(all_answered);
  EXPECT_EQ(gate.in_flight(), 0);
  EXPECT_TRUE(gate.Drain(absl::Now()));  // idempotent, and nothing is in flight
}

TEST(CallGateTest, ToGrpcStatusKeepsCodeAndMessage) {
  grpc::Status s = ToGrpcStatus(absl::UnavailableError("embert-sim is shutting down"));
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_EQ(s.error_message(), "embert-sim is shutting down");
  EXPECT_TRUE(ToGrpcStatus(absl::OkStatus()).ok());
}

}  // namespace
}  // namespace embert::rpc
