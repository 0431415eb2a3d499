// The state_dir's session logs (session_store.h): framing, compaction, removal, repair.
#include "embert/server/session_store.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"

namespace embert::server {
namespace {

state::v1::SessionRecord Record(const std::string& id, int steps) {
  state::v1::SessionRecord r;
  r.set_format(kSessionRecordFormat);
  r.set_session_id(id);
  r.set_steps(static_cast<uint32_t>(steps));
  r.set_model_state(std::string(1000 + steps, static_cast<char>('a' + steps % 26)));
  if (steps > 0) r.mutable_last_response()->set_step(static_cast<uint32_t>(steps - 1));
  return r;
}

std::string Dir() {
  static int n = 0;
  const std::string d = absl::StrCat(::testing::TempDir(), "/store_", getpid(), "_", n++);
  std::filesystem::remove_all(d);
  return d;
}

TEST(SessionStore, ParseLogReadsFramesAndStopsAtTheFirstBadOne) {
  std::string log = FrameRecord(Record("s", 0)) + FrameRecord(Record("s", 1));
  size_t good = 0;
  std::string error;
  auto records = ParseLog(log, &good, &error);
  ASSERT_EQ(records.size(), 2u);
  EXPECT_EQ(good, log.size());
  EXPECT_EQ(error, "");
  // every cut inside the second frame keeps the first record exactly
  const size_t first = FrameRecord(Record("s", 0)).size();
  for (size_t cut = first + 1; cut < log.size(); cut += 97) {
    records = ParseLog(log.substr(0, cut), &good, &error);
    ASSERT_EQ(records.size(), 1u) << cut;
    EXPECT_EQ(good, first);
    EXPECT_NE(error, "");
  }
  std::string flipped = log;
  flipped[first + 20] ^= 1;
  records = ParseLog(flipped, &good, &error);
  EXPECT_EQ(records.size(), 1u);
  EXPECT_NE(error.find("fails its checksum"), std::string::npos) << error;
}

TEST(SessionStore, LogsAreCompactedRemovedForGoodAndLoadedBack) {
  const std::string dir = Dir();
  {
    auto store = SessionStore::Open(dir, Durability::kStep);
    ASSERT_TRUE(store.ok()) << store.status();
    for (int t = 0; t <= 2 * kCompactAfterRecords + 1; ++t) ASSERT_TRUE((*store)->Append(Record("a", t)).ok());
    ASSERT_TRUE((*store)->Append(Record("b", 0)).ok());
    const auto size = std::filesystem::file_size(dir + "/sessions/a.log");
    // never more than kCompactAfterRecords snapshots in a log
    EXPECT_LE(size, kCompactAfterRecords * FrameRecord(Record("a", 2 * kCompactAfterRecords + 1)).size());
    EXPECT_EQ((*store)->bytes(), static_cast<int64_t>(size + std::filesystem::file_size(dir + "/sessions/b.log")));
    // a step that finishes after its session was closed does not bring the log back
    (*store)->Remove("b");
    ASSERT_TRUE((*store)->Append(Record("b", 1)).ok());
    EXPECT_FALSE(std::filesystem::exists(dir + "/sessions/b.log"));
    EXPECT_GT((*store)->syncs(), 0);
  }
  auto store = SessionStore::Open(dir, Durability::kInterval);
  ASSERT_TRUE(store.ok());
  SessionStore::Loaded loaded = (*store)->Load();
  ASSERT_EQ(loaded.records.size(), 1u);
  EXPECT_EQ(loaded.records[0].session_id(), "a");
  EXPECT_EQ(loaded.records[0].steps(), static_cast<uint32_t>(2 * kCompactAfterRecords + 1));
  EXPECT_TRUE(loaded.repaired.empty());
  EXPECT_TRUE(loaded.dropped.empty());
  // appends go on after a load
  ASSERT_TRUE((*store)->Append(Record("a", 2 * kCompactAfterRecords + 2)).ok());
  (*store)->Sync();
  EXPECT_EQ((*store)->syncs(), 1);
}

TEST(SessionStore, OpenSaysWhyAFolderCannotBeUsed) {
  const std::string file = Dir();
  { std::ofstream(file) << "a file, not a folder"; }
  auto store = SessionStore::Open(file, Durability::kStep);
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_NE(std::string(store.status().message()).find(file), std::string::npos) << store.status();
}

}  // namespace
}  // namespace embert::server
