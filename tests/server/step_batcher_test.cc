#include "embert/server/step_batcher.h"

#include <gtest/gtest.h>

#include <atomic>
#include <functional>
#include <map>
#include <thread>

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

std::unique_ptr<StepJob> Job(std::shared_ptr<SessionEntry> s, int tag, absl::BlockingCounter* done) {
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

// Closed-loop clients (each submits its next step as soon as its last is done) that start in
// two groups: the second group's steps queue up behind the first group's batch. The delay
// counts from when the worker is free, so the first group's next steps, which come a moment
// after that batch, join the waiting ones: batches of all 8, not two alternating cohorts of 4.
TEST(StepBatcherTest, CohortsMergeOnceTheWorkerIsFree) {
  Recorder rec;
  rec.delay = absl::Milliseconds(60);  // a batch's model time
  constexpr int kClients = 8, kRounds = 8;
  std::vector<std::shared_ptr<SessionEntry>> sessions;
  for (int i = 0; i < kClients; ++i) sessions.push_back(std::make_shared<SessionEntry>());
  absl::BlockingCounter finished(kClients);
  StepBatcher b({kClients, absl::Milliseconds(20), 1}, rec.Executor());
  // each client's loop lives in its jobs' done callbacks
  std::vector<std::function<void(int)>> submit(kClients);
  for (int i = 0; i < kClients; ++i) {
    submit[i] = [&, i](int round) {
      auto j = std::make_unique<StepJob>();
      j->session = sessions[i];
      j->output.step = round;
      j->done = [&, i, round](StepJob&) {
        if (round + 1 < kRounds) {
          std::thread([&, i, round] { submit[i](round + 1); }).detach();  // the client's turnaround
        } else {
          finished.DecrementCount();
        }
      };
      ASSERT_TRUE(b.Submit(std::move(j)).ok());
    };
  }
  for (int i = 0; i < kClients / 2; ++i) submit[i](0);
  // The first group's batch leaves at 20 ms and runs until 80 ms; the second group comes at
  // 30 ms, so counted from its arrival its wait would be over at 50 ms.
  absl::SleepFor(absl::Milliseconds(30));
  for (int i = kClients / 2; i < kClients; ++i) submit[i](0);
  finished.Wait();
  b.Stop();
  absl::MutexLock l(&rec.mu);
  // [A0] [B0 A1] [B1 A2] ... [B6 A7] [B7]: 7 of 9 batches full (alternating cohorts: none)
  int full = 0;
  for (const auto& batch : rec.batches) full += batch.size() == kClients ? 1 : 0;
  EXPECT_GE(full, kRounds - 2) << rec.batches.size() << " batches";
  EXPECT_LE(rec.batches.size(), static_cast<size_t>(kRounds + 2));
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
