// CallWithRetries (client/channel.h): which codes are retried, the backoff, the budget.
#include <grpcpp/grpcpp.h>

#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "absl/time/clock.h"
#include "embert/client/channel.h"

namespace embert::client {
namespace {

// A call that fails with `codes` in turn, then succeeds; it records what each attempt saw.
struct FakeCall {
  explicit FakeCall(std::vector<grpc::StatusCode> c) : codes(std::move(c)) {}
  std::vector<grpc::StatusCode> codes;
  std::vector<bool> had_deadline;
  std::vector<absl::Time> at;
  grpc::Status operator()(grpc::ClientContext* ctx) {
    at.push_back(absl::Now());
    had_deadline.push_back(ctx->deadline() > std::chrono::system_clock::now());
    const size_t i = at.size() - 1;
    return i < codes.size() ? grpc::Status(codes[i], "fake") : grpc::Status::OK;
  }
};

RetryPolicy Fast(absl::Duration budget = absl::Seconds(10)) {
  RetryPolicy p;
  p.initial_backoff = absl::Milliseconds(5);
  p.max_backoff = absl::Milliseconds(20);
  p.budget = budget;
  return p;
}

TEST(CallWithRetries, RetriesUnavailableAndDeadlineExceededWithGrowingBackoff) {
  FakeCall call({grpc::StatusCode::UNAVAILABLE, grpc::StatusCode::DEADLINE_EXCEEDED,
                 grpc::StatusCode::UNAVAILABLE, grpc::StatusCode::UNAVAILABLE});
  int retries = 0;
  grpc::Status s = CallWithRetries(
      Fast(), absl::Seconds(1), [&](grpc::ClientContext* c) { return call(c); }, &retries);
  EXPECT_TRUE(s.ok());
  EXPECT_EQ(retries, 4);
  ASSERT_EQ(call.at.size(), 5u);
  // 5, 10, 20, 20 ms apart (the cap), at least
  const absl::Duration expected[] = {absl::Milliseconds(5), absl::Milliseconds(10), absl::Milliseconds(20),
                                     absl::Milliseconds(20)};
  for (size_t i = 1; i < call.at.size(); ++i) EXPECT_GE(call.at[i] - call.at[i - 1], expected[i - 1]) << i;
  for (bool ahead : call.had_deadline) EXPECT_TRUE(ahead);  // every attempt had its deadline ahead of it
}

TEST(CallWithRetries, OtherCodesAreNotRetried) {
  for (grpc::StatusCode code : {grpc::StatusCode::NOT_FOUND, grpc::StatusCode::INVALID_ARGUMENT,
                                grpc::StatusCode::FAILED_PRECONDITION, grpc::StatusCode::UNAUTHENTICATED,
                                grpc::StatusCode::RESOURCE_EXHAUSTED}) {
    FakeCall call({code});
    int retries = 0;
    grpc::Status s = CallWithRetries(
        Fast(), absl::Seconds(1), [&](grpc::ClientContext* c) { return call(c); }, &retries);
    EXPECT_EQ(s.error_code(), code);
    EXPECT_EQ(retries, 0);
    EXPECT_EQ(call.at.size(), 1u);
  }
}

TEST(CallWithRetries, GivesUpWithTheLastStatusWhenTheBudgetIsSpent) {
  FakeCall call(std::vector<grpc::StatusCode>(1000, grpc::StatusCode::UNAVAILABLE));
  const absl::Time t0 = absl::Now();
  grpc::Status s = CallWithRetries(Fast(absl::Milliseconds(100)), absl::Seconds(1),
                                   [&](grpc::ClientContext* c) { return call(c); });
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_LT(absl::Now() - t0, absl::Milliseconds(100) + absl::Seconds(1));
  EXPECT_GT(call.at.size(), 2u);
  EXPECT_LT(call.at.size(), 20u);
  // a zero budget makes one attempt
  FakeCall once({grpc::StatusCode::UNAVAILABLE});
  s = CallWithRetries(Fast(absl::ZeroDuration()), absl::Seconds(1),
                      [&](grpc::ClientContext* c) { return once(c); });
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_EQ(once.at.size(), 1u);
}

TEST(ShouldRetry, OnlyTransientCodesWhileTheNextAttemptStartsWithinTheBudget) {
  const absl::Time now = absl::FromUnixSeconds(1000);
  const absl::Time give_up = now + absl::Seconds(1);
  for (grpc::StatusCode code : {grpc::StatusCode::UNAVAILABLE, grpc::StatusCode::DEADLINE_EXCEEDED}) {
    EXPECT_TRUE(ShouldRetry(code, now, absl::Milliseconds(999), give_up)) << code;
    EXPECT_FALSE(ShouldRetry(code, now, absl::Seconds(1), give_up)) << code;  // would start at give_up
    EXPECT_FALSE(ShouldRetry(code, give_up, absl::ZeroDuration(), give_up)) << code;
  }
  for (grpc::StatusCode code :
       {grpc::StatusCode::OK, grpc::StatusCode::CANCELLED, grpc::StatusCode::NOT_FOUND,
        grpc::StatusCode::INVALID_ARGUMENT, grpc::StatusCode::ALREADY_EXISTS,
        grpc::StatusCode::RESOURCE_EXHAUSTED, grpc::StatusCode::INTERNAL}) {
    EXPECT_FALSE(ShouldRetry(code, now, absl::ZeroDuration(), give_up)) << code;
  }
}

TEST(TimedCall, NamesTheServiceAddsTheTimeAndCountsRetries) {
  FakeCall call({grpc::StatusCode::UNAVAILABLE, grpc::StatusCode::NOT_FOUND});
  double ms = 1.0;
  int retries = 0;
  absl::Status s = TimedCall(
      "embert-sim", Fast(), absl::Seconds(1), [&](grpc::ClientContext* c) { return call(c); }, &ms, &retries);
  EXPECT_EQ(s.code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(s.message(), "embert-sim: fake");
  EXPECT_EQ(retries, 1);
  EXPECT_GE(ms, 1.0 + 5.0);  // the backoff of 5 ms is part of the call's time
  FakeCall gone(std::vector<grpc::StatusCode>(1, grpc::StatusCode::DEADLINE_EXCEEDED));
  s = TimedCall("embertd", NoRetries(), absl::Seconds(1), [&](grpc::ClientContext* c) { return gone(c); });
  EXPECT_EQ(s.code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_EQ(s.message(), "embertd is unreachable or went away: fake");
  EXPECT_EQ(gone.at.size(), 1u);
  FakeCall fine({});
  EXPECT_TRUE(
      TimedCall("embertd", Fast(), absl::Seconds(1), [&](grpc::ClientContext* c) { return fine(c); }).ok());
}

}  // namespace
}  // namespace embert::client
