#include "embert/server/session_registry.h"

#include "embert/rpc/server_support.h"

#include <gtest/gtest.h>

#include <set>
#include <vector>

namespace embert::server {
namespace {

class FakeClock {
 public:
  absl::Time Now() const { return now_; }
  void Advance(absl::Duration d) { now_ += d; }

 private:
  absl::Time now_ = absl::FromUnixSeconds(1000000);
};

NewSessionSpec Spec(absl::Duration idle = absl::Seconds(10), const std::string& tenant = "") {
  NewSessionSpec s;
  s.tenant = tenant;
  s.goal = "goal";
  s.instructions = {"walk.", "stop."};
  s.idle_timeout = idle;
  return s;
}

TEST(SessionIdTest, IdsAre128RandomBitsInHex) {
  std::set<std::string> ids;
  int ones = 0;
  for (int i = 0; i < 1000; ++i) {
    std::string id = rpc::NewRandomId();
    ASSERT_EQ(id.size(), 32u);
    for (char c : id) {
      ASSERT_TRUE((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f')) << id;
      int nibble = c <= '9' ? c - '0' : c - 'a' + 10;
      ones += __builtin_popcount(nibble);
    }
    ids.insert(id);
  }
  EXPECT_EQ(ids.size(), 1000u);
  // 128000 random bits: half set, within 1% (about 11 standard deviations)
  EXPECT_NEAR(ones, 64000, 1280);
}

TEST(SessionRegistryTest, SessionsBelongToTheirTenantWithinItsLimits) {
  FakeClock clock;
  SessionRegistry r({8, int64_t{1} << 30, /*tenant_max_sessions=*/2, /*tenant_max_bytes=*/0},
                    [&] { return clock.Now(); });
  auto a = r.Create(Spec(absl::Seconds(10), "alice"));
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ((*a)->tenant, "alice");
  // bob is told what he would be told for an id nobody created
  const std::string never(32, '0');
  for (absl::Status status :
       std::vector<absl::Status>{r.Find((*a)->id, "bob").status(), r.Acquire((*a)->id, "bob").status(),
                                 r.Remove((*a)->id, "bob").status()}) {
    EXPECT_EQ(status.code(), absl::StatusCode::kNotFound);
    std::string m(status.message());
    m.replace(m.find((*a)->id), (*a)->id.size(), never);
    EXPECT_EQ(m, std::string(r.Find(never, "bob").status().message()));
  }
  ASSERT_TRUE(r.Acquire((*a)->id, "alice").ok());
  r.Release(**a, 5000);
  ASSERT_TRUE(r.Create(Spec(absl::Seconds(10), "alice")).ok());
  auto third = r.Create(Spec(absl::Seconds(10), "alice"));
  EXPECT_EQ(third.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(std::string(third.status().message()).find("tenant_max_sessions = 2"), std::string::npos);
  EXPECT_TRUE(r.Create(Spec(absl::Seconds(10), "bob")).ok());  // bob has room of his own

  auto usage = r.Usage();
  EXPECT_EQ(usage["alice"].sessions, 2);
  EXPECT_EQ(usage["alice"].steps, 1u);
  EXPECT_EQ(usage["bob"].sessions, 1);
  EXPECT_EQ(usage["alice"].bytes + usage["bob"].bytes, r.bytes());
  ASSERT_TRUE(r.Remove((*a)->id, "alice").ok());
  EXPECT_EQ(r.Usage()["alice"].sessions, 1);
  EXPECT_EQ(r.Usage()["alice"].bytes + r.Usage()["bob"].bytes, r.bytes());

  // an expired session is "expired" to its tenant and unknown to others
  auto b = r.Create(Spec(absl::Seconds(10), "alice"));
  ASSERT_TRUE(b.ok());
  clock.Advance(absl::Seconds(11));
  r.ExpireIdle();
  EXPECT_NE(std::string(r.Find((*b)->id, "alice").status().message()).find("expired"), std::string::npos);
  EXPECT_EQ(std::string(r.Find((*b)->id, "bob").status().message()).find("expired"), std::string::npos);
  // every session was idle past its timeout: nothing is held, the steps stay counted
  EXPECT_EQ(r.size(), 0);
  EXPECT_EQ(r.Usage()["alice"].sessions, 0);
  EXPECT_EQ(r.Usage()["alice"].bytes, 0);
  EXPECT_EQ(r.Usage()["alice"].steps, 1u);
}

TEST(SessionRegistryTest, CreateFindAcquireRemove) {
  FakeClock clock;
  SessionRegistry r({4, int64_t{1} << 30}, [&] { return clock.Now(); });
  auto a = r.Create(Spec());
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(r.size(), 1);
  EXPECT_EQ((*a)->goal, "goal");
  clock.Advance(absl::Seconds(3));
  absl::Duration idle;
  auto found = r.Find((*a)->id, "", &idle);
  ASSERT_TRUE(found.ok());
  EXPECT_EQ(idle, absl::Seconds(3));
  EXPECT_EQ(found->get(), a->get());
  auto acquired = r.Acquire((*a)->id, "");
  ASSERT_TRUE(acquired.ok());
  r.Release(**acquired, 1000);
  ASSERT_TRUE(r.Find((*a)->id, "", &idle).ok());
  EXPECT_EQ(idle, absl::ZeroDuration());
  EXPECT_EQ(r.bytes(), 1000);
  auto removed = r.Remove((*a)->id, "");
  ASSERT_TRUE(removed.ok());
  EXPECT_EQ(r.size(), 0);
  EXPECT_EQ(r.bytes(), 0);
  absl::Status again = r.Find((*a)->id, "").status();
  EXPECT_EQ(again.code(), absl::StatusCode::kNotFound);
  EXPECT_NE(again.message().find((*a)->id), absl::string_view::npos);
  EXPECT_EQ(r.Remove((*a)->id, "").status().code(), absl::StatusCode::kNotFound);
}

TEST(SessionRegistryTest, CountLimitSaysWhichLimit) {
  SessionRegistry r({2, int64_t{1} << 30});
  ASSERT_TRUE(r.Create(Spec()).ok());
  ASSERT_TRUE(r.Create(Spec()).ok());
  absl::Status s = r.Create(Spec()).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(s.message().find("max_sessions = 2"), absl::string_view::npos) << s;
}

TEST(SessionRegistryTest, ByteLimitChargesTheLargestSteppedSize) {
  SessionRegistry r({100, 10000});
  auto a = r.Create(Spec());
  ASSERT_TRUE(a.ok());
  // after a step the session holds 6000 bytes; a new one is charged as much
  ASSERT_TRUE(r.Acquire((*a)->id, "").ok());
  r.Release(**a, 6000);
  EXPECT_EQ(r.bytes(), 6000);
  absl::Status s = r.Create(Spec()).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(s.message().find("max_session_bytes = 10000"), absl::string_view::npos) << s;
  ASSERT_TRUE(r.Remove((*a)->id, "").ok());
  EXPECT_EQ(r.bytes(), 0);
  auto b = r.Create(Spec());
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(r.bytes(), 6000);
}

TEST(SessionRegistryTest, IdleSessionsExpireUnlessBusy) {
  FakeClock clock;
  SessionRegistry r({10, int64_t{1} << 30}, [&] { return clock.Now(); });
  auto idle = r.Create(Spec(absl::Seconds(10)));
  auto busy = r.Create(Spec(absl::Seconds(10)));
  auto patient = r.Create(Spec(absl::Seconds(60)));
  ASSERT_TRUE(idle.ok() && busy.ok() && patient.ok());
  ASSERT_TRUE(r.Acquire((*busy)->id, "").ok());
  clock.Advance(absl::Seconds(9));
  EXPECT_TRUE(r.ExpireIdle().empty());
  clock.Advance(absl::Seconds(2));
  std::vector<std::string> gone = r.ExpireIdle();
  ASSERT_EQ(gone.size(), 1u);
  EXPECT_EQ(gone[0], (*idle)->id);
  absl::Status s = r.Acquire((*idle)->id, "").status();
  EXPECT_EQ(s.code(), absl::StatusCode::kNotFound);
  EXPECT_NE(s.message().find("expired"), absl::string_view::npos) << s;
  // the busy one's clock restarts when its step ends
  r.Release(**busy, 10);
  clock.Advance(absl::Seconds(9));
  EXPECT_TRUE(r.ExpireIdle().empty());
  clock.Advance(absl::Seconds(1));
  EXPECT_EQ(r.ExpireIdle().size(), 1u);
  EXPECT_EQ(r.size(), 1);
  clock.Advance(absl::Seconds(60));
  EXPECT_EQ(r.ExpireIdle().size(), 1u);
  EXPECT_EQ(r.size(), 0);
  EXPECT_EQ(r.bytes(), 0);
}

}  // namespace
}  // namespace embert::server
