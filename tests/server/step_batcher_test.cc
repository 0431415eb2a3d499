#include "embert/server/step_batcher.h"

#include <gtest/gtest.h>

#include <atomic>
#include <map>

#include "absl/synchronization/blocking_counter.h"
#include "embert/server/session_registry.h"

namespace embert::server {
namespace {

// records every batch the batcher hands over
struct Recorder {
  absl::Mutex mu;
  std::vector<std::vector<std::pair<const SessionEntry*, int>>> batches;
  absl::Duration delay = absl::ZeroDuration();

  StepBatcher::Executor Executor() {
    return [this](std::span<StepJob* const> jobs) {
      absl::SleepFor(delay);
      absl::MutexLock l(&mu);
      std::vector<std::pair<const SessionEntry*, int>> b;
      for (StepJob* j : jobs) b.emplace_back(j->session.get(), j->output.step);
      batches.push_back(b);
    };
  }
};

std::unique_ptr<StepJob> Job(std::shared_ptr<SessionEntry> s, int tag,
                             absl::BlockingCounter* done) {
  auto j = std::make_unique<StepJob>();
  j->session = std::move(s);
  j->output.step = tag;  // the executor sees the tag
  j->done = [done](StepJob&) { done->DecrementCount(); };
  return j;
}

TEST(StepBatcherTest, GathersConcurrentSessionsUpToMaxBatch) {
  Recorder rec;
  std::vector<std::shared_ptr<SessionEntry>> sessions;
  for (int i = 0; i < 6; ++i) sessions.push_back(std::make_shared<SessionEntry>());
  absl::BlockingCounter done(6);
  {
    StepBatcher b({4, absl::Milliseconds(200), 1}, rec.Executor());
    for (int i = 0; i < 6; ++i) ASSERT_TRUE(b.Submit(Job(sessions[i], i, &done)).ok());
    done.Wait();
  }
  ASSERT_EQ(rec.batches.size(), 2u);
  EXPECT_EQ(rec.batches[0].size(), 4u);
  EXPECT_EQ(rec.batches[1].size(), 2u);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(rec.batches[0][i].second, i);
}

TEST(StepBatcherTest, WaitsAtMostTheQueueDelay) {
  Recorder rec;
  auto s = std::make_shared<SessionEntry>();
  absl::BlockingCounter done(1);
  StepBatcher b({8, absl::Milliseconds(30), 1}, rec.Executor());
  absl::Time t0 = absl::Now();
  ASSERT_TRUE(b.Submit(Job(s, 0, &done)).ok());
  done.Wait();
  absl::Duration waited = absl::Now() - t0;
  EXPECT_GE(waited, absl::Milliseconds(29));
  EXPECT_LT(waited, absl::Seconds(2));
  EXPECT_EQ(rec.batches.size(), 1u);
}

TEST(StepBatcherTest, OneSessionsStepsRunAloneAndInOrder) {
  Recorder rec;
  rec.delay = absl::Milliseconds(2);
  auto a = std::make_shared<SessionEntry>();
  auto b = std::make_shared<SessionEntry>();
  absl::BlockingCounter done(20);
  {
    StepBatcher batcher({8, absl::Milliseconds(5), 3}, rec.Executor());
    for (int i = 0; i < 10; ++i) {
      ASSERT_TRUE(batcher.Submit(Job(a, i, &done)).ok());
      ASSERT_TRUE(batcher.Submit(Job(b, 100 + i, &done)).ok());
    }
    done.Wait();
  }
  std::map<const SessionEntry*, std::vector<int>> order;
  for (const auto& batch : rec.batches) {
    std::set<const SessionEntry*> in_batch;
    for (const auto& [s, tag] : batch) {
      EXPECT_TRUE(in_batch.insert(s).second) << "a session twice in one batch";
      order[s].push_back(tag);
    }
  }
  ASSERT_EQ(order[a.get()].size(), 10u);
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(order[a.get()][i], i);
    EXPECT_EQ(order[b.get()][i], 100 + i);
  }
}

TEST(StepBatcherTest, StopRunsWhatIsQueuedThenRefuses) {
  Recorder rec;
  std::vector<std::shared_ptr<SessionEntry>> sessions;
  for (int i = 0; i < 3; ++i) sessions.push_back(std::make_shared<SessionEntry>());
  absl::BlockingCounter done(3);
  StepBatcher b({8, absl::Seconds(60), 1}, rec.Executor());
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(b.Submit(Job(sessions[i], i, &done)).ok());
  // the hour-long queue delay is cut short by Stop()
  absl::Time t0 = absl::Now();
  b.Stop();
  done.Wait();
  EXPECT_LT(absl::Now() - t0, absl::Seconds(5));
  ASSERT_EQ(rec.batches.size(), 1u);
  EXPECT_EQ(rec.batches[0].size(), 3u);
  absl::BlockingCounter unused(1);
  EXPECT_EQ(b.Submit(Job(sessions[0], 9, &unused)).code(), absl::StatusCode::kUnavailable);
}

}  // namespace
}  // namespace embert::server
