// Which trajectories datagen and the DAgger rollouts take (embert/datagen/selection.h): train
// runs leave the development split out, at the strides the shipped model was trained with too.
#include "embert/datagen/selection.h"

#include <gtest/gtest.h>

#include <set>
#include <vector>

#include "embert/datagen/manifest.h"
#include "embert/sim/alfred.h"
#include "nlohmann/json.hpp"

namespace embert::datagen {
namespace {

constexpr int kTrain = 6574;  // the local copy's train trajectories (sim's DevSplitTest checks it)

std::vector<int> Dev() {
  std::vector<int> out;
  for (int i = 0; i < kTrain; ++i) {
    if (sim::InDevSplit(i)) out.push_back(i);
  }
  return out;
}

TEST(Selection, TrainRunsLeaveTheDevelopmentSplitOut) {
  const std::vector<int> dev_list = Dev();
  ASSERT_EQ(dev_list.size(), 213u);
  const std::set<int> dev(dev_list.begin(), dev_list.end());
  // datagen's stride 3 and the DAgger rollouts' stride 12 (the shipped model's recipe)
  for (int stride : {1, 3, 6, 12}) {
    const std::vector<int> all = SelectTrajectories({stride, 0, false}, kTrain);
    const std::vector<int> kept = SelectTrajectories({stride, 0, true}, kTrain);
    int overlap = 0;
    for (int i : all) overlap += static_cast<int>(dev.count(i));
    for (int i : kept) EXPECT_EQ(dev.count(i), 0u) << "stride " << stride << " takes dev's " << i;
    EXPECT_EQ(kept.size() + overlap, all.size()) << stride;
    for (int i : all) EXPECT_EQ(i % stride, 0);
  }
  EXPECT_EQ(SelectTrajectories({3, 0, false}, kTrain).size(), 2192u);
  EXPECT_EQ(SelectTrajectories({3, 0, true}, kTrain).size(), 2192u - 71u);
  EXPECT_EQ(SelectTrajectories({12, 0, true}, kTrain).size(), 548u - 18u);
  EXPECT_EQ(SelectTrajectories({1, 0, true}, kTrain).size(), 6574u - 213u);
  // the limit counts what is taken; a stride of dev's own leaves nothing
  EXPECT_EQ(SelectTrajectories({3, 2, true}, kTrain), (std::vector<int>{3, 6}));
  EXPECT_EQ(SelectTrajectories({3, 2, false}, kTrain), (std::vector<int>{0, 3}));
  EXPECT_TRUE(SelectTrajectories({31, 0, true}, kTrain).empty());
}

TEST(Selection, OnlyTrainLeavesDevOut) {
  EXPECT_TRUE(LeavesOutDev("train", false));
  EXPECT_FALSE(LeavesOutDev("train", true));
  EXPECT_FALSE(LeavesOutDev("valid_seen", false));
  EXPECT_FALSE(LeavesOutDev("dev", false));
}

// the manifest says so, and only then: folders written before stay resumable
TEST(Selection, TheManifestNamesWhatWasLeftOut) {
  ManifestParams p;
  p.split = "train";
  p.leaves_out_dev = true;
  const nlohmann::json with = nlohmann::json::parse(Manifest(p).Text());
  EXPECT_EQ(with["selection"]["left_out"], "dev");
  p.leaves_out_dev = false;
  const nlohmann::json without = nlohmann::json::parse(Manifest(p).Text());
  EXPECT_FALSE(without["selection"].contains("left_out"));
}

}  // namespace
}  // namespace embert::datagen
