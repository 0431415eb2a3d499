// The generic idle-expiring registry (rpc/idle_registry.h) that holds
// embertd's sessions and embert-sim's episodes.
#include "embert/rpc/idle_registry.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <memory>
#include <string>

namespace embert::rpc {
namespace {

using ::testing::HasSubstr;

struct Thing : IdleEntry {
  int payload = 0;
};

class IdleRegistryTest : public ::testing::Test {
 protected:
  IdleRegistry<Thing> Make(IdleRegistryLimits limits) {
    return IdleRegistry<Thing>({"thing", "things", "retry the same request"}, limits,
                               [this] { return now_; });
  }
  static std::shared_ptr<Thing> New(const std::string& tenant = "", absl::Duration idle = absl::Seconds(10)) {
    auto t = std::make_shared<Thing>();
    t->tenant = tenant;
    t->idle_timeout = idle;
    return t;
  }

  absl::Time now_ = absl::FromUnixSeconds(1000000);
};

TEST_F(IdleRegistryTest, FreshAndProposedIds) {
  IdleRegistry<Thing> r = Make({});
  auto a = r.Insert(New(), 0);
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ((*a)->id.size(), 32u);
  EXPECT_EQ((*a)->created, now_);
  auto b = r.Insert(New(), 0, "mine");
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ((*b)->id, "mine");
  // a proposed id that is open: refused with what a retry must do
  absl::Status again = r.Insert(New(), 0, "mine").status();
  EXPECT_EQ(again.code(), absl::StatusCode::kAlreadyExists);
  EXPECT_EQ(again.message(), "thing_id = \"mine\" is already open (retry the same request)");
  EXPECT_EQ(r.size(), 2);
  // the same through a reservation, which the caller keeps and gives back
  auto slot = r.Reserve("");
  ASSERT_TRUE(slot.ok());
  EXPECT_EQ(r.Add(New(), *slot, "mine").status().code(), absl::StatusCode::kAlreadyExists);
  EXPECT_EQ(r.Usage()[""].entries, 3);
  r.Unreserve(*slot);
  EXPECT_EQ(r.Usage()[""].entries, 2);
  EXPECT_EQ(r.Acquire("mine", "")->get(), b->get());
}

TEST_F(IdleRegistryTest, CountLimitsOfTheServerAndOfEachTenantCountReservations) {
  IdleRegistry<Thing> r = Make({/*max_entries=*/3, int64_t{1} << 40, /*tenant_max_entries=*/2, 0});
  auto held = r.Reserve("alice");
  ASSERT_TRUE(held.ok());
  ASSERT_TRUE(r.Insert(New("alice"), 0).ok());
  absl::Status third = r.Insert(New("alice"), 0).status();
  EXPECT_EQ(third.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(third.message(), HasSubstr("tenant \"alice\" holds 2 open things, tenant_max_things = 2"));
  ASSERT_TRUE(r.Insert(New("bob"), 0).ok());  // bob has room of his own
  absl::Status full = r.Reserve("carol").status();
  EXPECT_EQ(full.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(full.message(), HasSubstr("thing limit reached: 3 open things, max_things = 3"));
  // the reserved slot, once added, is still one of alice's two
  ASSERT_TRUE(r.Add(New(), *held).ok());
  EXPECT_EQ(r.size(), 3);
  EXPECT_EQ(r.Usage()["alice"].entries, 2);
}

TEST_F(IdleRegistryTest, ByteLimitsChargeTheLargestReleasedSize) {
  IdleRegistry<Thing> r = Make({100, /*max_bytes=*/1500, 0, /*tenant_max_bytes=*/700});
  auto a = r.Insert(New("alice"), 300);
  ASSERT_TRUE(a.ok());
  absl::Status over = r.Insert(New("alice"), 500).status();
  EXPECT_EQ(over.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(over.message(), HasSubstr("tenant \"alice\" holds 300 bytes + 500 for a new thing exceeds "
                                        "tenant_max_thing_bytes = 700"));
  // a call grows the entry to 600 bytes: every new entry is charged as much
  ASSERT_TRUE(r.Acquire((*a)->id, "alice").ok());
  r.Release(**a, 600);
  EXPECT_EQ(r.bytes(), 600);
  EXPECT_EQ(r.Usage()["alice"].uses, 1u);
  auto b = r.Insert(New("bob"), 10);
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(r.bytes(), 1200);  // 600 and bob's 600
  absl::Status server = r.Insert(New("carol"), 10).status();
  EXPECT_THAT(server.message(), HasSubstr("thing memory limit reached: 1200 bytes held + 600 for a new thing "
                                          "exceeds max_thing_bytes = 1500"));
  // a release without a size keeps the charge and counts no use
  ASSERT_TRUE(r.Acquire((*b)->id, "bob").ok());
  r.Release(**b);
  EXPECT_EQ(r.bytes(), 1200);
  EXPECT_EQ(r.Usage()["bob"].uses, 0u);
  ASSERT_TRUE(r.Remove((*a)->id, "alice").ok());
  EXPECT_EQ(r.bytes(), 600);
  EXPECT_EQ(r.Usage()["alice"].bytes, 0);
}

TEST_F(IdleRegistryTest, IdleEntriesExpireUnlessBusyAndSayExpiredToTheirTenantOnly) {
  IdleRegistry<Thing> r = Make({});
  auto idle = r.Insert(New("alice"), 0);
  auto busy = r.Insert(New("alice"), 0);
  auto patient = r.Insert(New("alice", absl::Seconds(60)), 0);
  ASSERT_TRUE(idle.ok() && busy.ok() && patient.ok());
  ASSERT_TRUE(r.Acquire((*busy)->id, "alice").ok());
  now_ += absl::Seconds(10) - absl::Milliseconds(1);
  EXPECT_TRUE(r.ExpireIdle().empty());
  absl::Duration unused;
  ASSERT_TRUE(r.Find((*idle)->id, "alice", &unused).ok());  // reading is not a use
  EXPECT_EQ(unused, absl::Seconds(10) - absl::Milliseconds(1));
  now_ += absl::Milliseconds(1);
  EXPECT_EQ(r.ExpireIdle(), std::vector<std::string>{(*idle)->id});
  absl::Status mine = r.Acquire((*idle)->id, "alice").status();
  EXPECT_EQ(mine.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(mine.message(), HasSubstr("expired after its idle timeout"));
  // to another tenant it is an id nobody created, word for word
  std::string theirs(r.Find((*idle)->id, "bob").status().message());
  const std::string never(32, '0');
  theirs.replace(theirs.find((*idle)->id), (*idle)->id.size(), never);
  EXPECT_EQ(theirs, std::string(r.Find(never, "alice").status().message()));
  EXPECT_THAT(theirs, HasSubstr("thing_id \"" + never + "\" not found"));
  // the busy one's clock restarts when its call ends
  r.Release(**busy);
  now_ += absl::Seconds(9);
  EXPECT_TRUE(r.ExpireIdle().empty());
  now_ += absl::Seconds(1);
  EXPECT_EQ(r.ExpireIdle(), std::vector<std::string>{(*busy)->id});
  EXPECT_EQ(r.size(), 1);
  EXPECT_EQ(r.Usage()["alice"].entries, 1);
}

TEST_F(IdleRegistryTest, AcquireReleaseRemoveAndTenants) {
  IdleRegistry<Thing> r = Make({});
  auto a = r.Insert(New("alice"), 100);
  ASSERT_TRUE(a.ok());
  (*a)->payload = 7;
  for (absl::Status s : {r.Acquire((*a)->id, "bob").status(), r.Find((*a)->id, "bob").status(),
                         r.Remove((*a)->id, "bob").status()}) {
    EXPECT_EQ(s.code(), absl::StatusCode::kNotFound) << s;
  }
  auto got = r.Acquire((*a)->id, "alice");
  ASSERT_TRUE(got.ok());
  EXPECT_EQ((*got)->payload, 7);
  // removed while a call holds it: the call completes, and charges nothing any more
  ASSERT_TRUE(r.Remove((*a)->id, "alice").ok());
  EXPECT_EQ(r.bytes(), 0);
  r.Release(**got, 5000);
  EXPECT_EQ(r.bytes(), 0);
  EXPECT_EQ(r.Usage()["alice"].uses, 1u);
  EXPECT_EQ(r.Remove((*a)->id, "alice").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(IdleRegistryTest, RestoreKeepsTheIdAndSkipsTheLimits) {
  IdleRegistry<Thing> r = Make({/*max_entries=*/1, /*max_bytes=*/100, 0, 0});
  ASSERT_TRUE(r.Insert(New(), 50).ok());
  auto back = New();
  back->id = "restored";
  ASSERT_TRUE(r.Restore(back, 500).ok());
  EXPECT_EQ(r.size(), 2);
  EXPECT_EQ(r.bytes(), 550);
  auto twice = New();
  twice->id = "restored";
  absl::Status s = r.Restore(twice, 1);
  EXPECT_EQ(s.code(), absl::StatusCode::kAlreadyExists);
  EXPECT_EQ(s.message(), "thing_id = \"restored\" is already open");
  EXPECT_TRUE(r.Acquire("restored", "").ok());
}

}  // namespace
}  // namespace embert::rpc
