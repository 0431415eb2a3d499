// Same scene and actions give a bit-identical world hash, within a process
// and across processes (the sim_world_hash tool prints the hash of a run).
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>
#include <string>

#include "absl/strings/str_format.h"
#include "embert/sim/world.h"
#include "test_scene.h"

namespace embert::sim {
namespace {

uint64_t FreshRun() {
  auto w = World::Create(testing::KitchenScene());
  EXPECT_TRUE(w.ok());
  return testing::RunScript(**w);
}

std::string RunTool() {
  const std::string cmd = std::string(EMBERT_BINARY_DIR) + "/bin/sim_world_hash";
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return "";
  char buf[64] = {0};
  std::string out;
  while (std::fgets(buf, sizeof(buf), p) != nullptr) out += buf;
  pclose(p);
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out;
}

TEST(DeterminismTest, SameActionsSameHash) {
  const uint64_t a = FreshRun(), b = FreshRun();
  EXPECT_EQ(a, b);
  // a different action sequence changes the hash
  auto w = World::Create(testing::KitchenScene());
  ASSERT_TRUE(w.ok());
  const uint64_t start = (*w)->Hash();
  (*w)->Act({ActionType::kRotateLeft});
  EXPECT_NE((*w)->Hash(), start);
  EXPECT_NE((*w)->Hash(), a);
}

TEST(DeterminismTest, AcrossProcesses) {
  const std::string want = absl::StrFormat("%016x", FreshRun());
  const std::string first = RunTool(), second = RunTool();
  ASSERT_FALSE(first.empty()) << "sim_world_hash did not run";
  EXPECT_EQ(first, want);
  EXPECT_EQ(second, want);
}

}  // namespace
}  // namespace embert::sim
