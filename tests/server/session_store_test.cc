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

// a model state whose step t changed one 4 KB slot, as a ring memory does
std::string State(int t) {
  std::string s(64 * 1024, '\0');
  for (int k = 0; k <= t; ++k)
    s.replace(static_cast<size_t>(k % 16) * 4096, 4096, 4096, static_cast<char>('a' + k % 26));
  return s;
}

TEST(SessionStore, ParseLogAppliesPatchesAndStopsAtTheFirstBadRecord) {
  state::v1::SessionRecord full = Record("s", 0), patch = Record("s", 1);
  full.set_model_state(State(0));
  full.set_model_state_size(State(0).size());
  patch.clear_model_state();
  patch.set_model_state_size(State(1).size());
  ASSERT_TRUE(MakePatch(State(0), State(1), &patch));
  ASSERT_EQ(patch.model_patches_size(), 1);
  EXPECT_EQ(patch.model_patches(0).offset(), 4096u);
  EXPECT_EQ(patch.model_patches(0).data().size(), 4096u);
  const std::string first = FrameRecord(full);
  const std::string log = first + FrameRecord(patch);
  ParsedLog parsed = ParseLog(log);
  ASSERT_TRUE(parsed.last.has_value());
  EXPECT_EQ(parsed.records, 2);
  EXPECT_EQ(parsed.good_bytes, log.size());
  EXPECT_EQ(parsed.error, "");
  EXPECT_EQ(parsed.last->steps(), 1u);
  EXPECT_EQ(parsed.last->model_state(), State(1));
  // every cut inside the second record gives the first state exactly
  for (size_t cut = first.size() + 1; cut < log.size(); cut += 397) {
    parsed = ParseLog(log.substr(0, cut));
    ASSERT_EQ(parsed.records, 1) << cut;
    EXPECT_EQ(parsed.good_bytes, first.size());
    EXPECT_EQ(parsed.last->model_state(), State(0));
    EXPECT_NE(parsed.error, "");
  }
  std::string flipped = log;
  flipped[first.size() + 20] ^= 1;
  parsed = ParseLog(flipped);
  EXPECT_EQ(parsed.records, 1);
  EXPECT_NE(parsed.error.find("fails its checksum"), std::string::npos) << parsed.error;
  // a patch with no full record before it restores nothing
  parsed = ParseLog(FrameRecord(patch));
  EXPECT_FALSE(parsed.last.has_value());
  EXPECT_NE(parsed.error.find("does not fit the state before it"), std::string::npos) << parsed.error;
  // a step that changed nothing is a patch of no ranges
  state::v1::SessionRecord same = Record("s", 2);
  same.clear_model_state();
  same.set_model_state_size(State(1).size());
  ASSERT_TRUE(MakePatch(State(1), State(1), &same));
  EXPECT_EQ(same.model_patches_size(), 0);
  parsed = ParseLog(log + FrameRecord(same));
  EXPECT_EQ(parsed.records, 3);
  EXPECT_EQ(parsed.last->model_state(), State(1));
  // a change of most of the state is not worth a patch
  state::v1::SessionRecord unused;
  EXPECT_FALSE(MakePatch(State(0), std::string(State(0).size(), 'z'), &unused));
  EXPECT_FALSE(MakePatch(State(0), State(0) + "x", &unused));
}

TEST(SessionStore, LogsArePatchedCompactedRemovedForGoodAndLoadedBack) {
  const std::string dir = Dir();
  constexpr int kSteps = 40;
  {
    auto store = SessionStore::Open(dir, Durability::kStep);
    ASSERT_TRUE(store.ok()) << store.status();
    for (int t = 0; t <= kSteps; ++t) {
      state::v1::SessionRecord r = Record("a", t);
      r.set_model_state(State(t));
      ASSERT_TRUE((*store)->Append(r).ok());
    }
    ASSERT_TRUE((*store)->Append(Record("b", 0)).ok());
    // a full record, and patches that together stay within another one
    const auto size = std::filesystem::file_size(dir + "/sessions/a.log");
    EXPECT_LT(size, 2 * State(0).size() + 4096 + 1024);
    EXPECT_EQ((*store)->bytes(),
              static_cast<int64_t>(size + std::filesystem::file_size(dir + "/sessions/b.log")));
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
  EXPECT_EQ(loaded.records[0].steps(), static_cast<uint32_t>(kSteps));
  EXPECT_EQ(loaded.records[0].model_state(), State(kSteps));
  EXPECT_TRUE(loaded.repaired.empty());
  EXPECT_TRUE(loaded.dropped.empty());
  // appends go on after a load, and load back again
  state::v1::SessionRecord next = Record("a", kSteps + 1);
  next.set_model_state(State(kSteps + 1));
  ASSERT_TRUE((*store)->Append(next).ok());
  (*store)->Sync();
  EXPECT_EQ((*store)->syncs(), 1);
  store->reset();
  auto again = SessionStore::Open(dir, Durability::kStep);
  ASSERT_TRUE(again.ok());
  loaded = (*again)->Load();
  ASSERT_EQ(loaded.records.size(), 1u);
  EXPECT_EQ(loaded.records[0].model_state(), State(kSteps + 1));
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
