// The ALFRED rendering checks on a fixed subset (the full figures come from
// embert-render-checks; see docs/rendering.md).
#include "alfred_checks.h"

#include <cstdio>
#include <filesystem>

#include "embert/sim/alfred.h"
#include "gtest/gtest.h"

namespace embert::render_checks {
namespace {

class AlfredChecks : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!std::filesystem::exists(std::string(EMBERT_ALFRED_DIR) + "/json_2.1.0/valid_seen")) {
      return;
    }
    auto r = sim::render::Renderer::Create({});
    ASSERT_TRUE(r.ok()) << r.status();
    renderer_ = r->release();
  }
  static void TearDownTestSuite() {
    delete renderer_;
    renderer_ = nullptr;
  }
  void SetUp() override {
    if (renderer_ == nullptr) GTEST_SKIP() << "ALFRED data not prepared (scripts/setup)";
  }
  static sim::render::Renderer* renderer_;
};
sim::render::Renderer* AlfredChecks::renderer_ = nullptr;

// every 4th valid_seen trajectory: 63 of 251, all seven task types
TEST_F(AlfredChecks, AgreementAndReplayThroughMasksOnASubset) {
  auto valid = sim::AlfredSource::Create(EMBERT_ALFRED_DIR, "valid_seen");
  ASSERT_TRUE(valid.ok()) << valid.status();
  AgreementCounts agreement;
  MaskReplayCounts replay;
  for (int i = 0; i < (*valid)->size(); i += 4) {
    auto ep = (*valid)->Load(i);
    ASSERT_TRUE(ep.ok()) << ep.status();
    CheckEpisode(*ep, *renderer_, &agreement, &replay);
  }
  EXPECT_GT(agreement.interactions, 100);
  std::printf("subset: agreement %d/%d, through masks %d/%d of the by-id successes\n", agreement.agree,
              agreement.interactions, replay.success_of_by_id, replay.by_id_success);
  // the target: rendered and geometric visibility agree in >= 95%
  EXPECT_GE(agreement.rate(), 0.95) << (agreement.disagreements.empty() ? ""
                                                                        : agreement.disagreements.front());
  // masks against replay by object id: held near the measured level (58/63 on
  // this subset, 92%); the 93% of trajectories is measured on all of
  // valid_seen by embert-render-checks (235/251), docs/rendering.md
  EXPECT_GT(replay.by_id_success, 30);
  EXPECT_GE(replay.rate_of_by_id(), 0.90) << (replay.failures.empty() ? "" : replay.failures.front());
}

TEST_F(AlfredChecks, NearestCentroidOnFeaturesFromTrainScenes) {
  auto valid = sim::AlfredSource::Create(EMBERT_ALFRED_DIR, "valid_seen");
  auto train = sim::AlfredSource::Create(EMBERT_ALFRED_DIR, "train");
  ASSERT_TRUE(valid.ok() && train.ok());
  sim::render::Perception perception;
  FeatureSet train_set, test_set;
  for (int i = 0; i < (*train)->size(); i += 120) {
    auto ep = (*train)->Load(i);
    if (ep.ok()) CollectFeatures(*ep, *renderer_, perception, 8, 100, &train_set);
  }
  for (int i = 0; i < (*valid)->size(); i += 24) {
    auto ep = (*valid)->Load(i);
    if (ep.ok()) CollectFeatures(*ep, *renderer_, perception, 8, 100, &test_set);
  }
  const ClassifierResult r = NearestCentroid(train_set, test_set);
  EXPECT_GT(r.test, 200);
  EXPECT_GE(r.accuracy(), 0.80) << r.correct << "/" << r.test;
}

TEST(NearestCentroid, SeparatesTwoClusters) {
  FeatureSet train, test;
  for (int i = 0; i < 20; ++i) {
    std::array<float, sim::render::kVisualFeatureDim> f{};
    f[0] = static_cast<float>(i % 2) + 0.01f * static_cast<float>(i);
    f[1] = 0.001f * static_cast<float>(i);
    (i < 14 ? train : test).features.push_back(f);
    (i < 14 ? train : test).labels.push_back(i % 2 ? "B" : "A");
  }
  const ClassifierResult r = NearestCentroid(train, test);
  EXPECT_EQ(r.classes, 2);
  EXPECT_EQ(r.correct, r.test);
}

}  // namespace
}  // namespace embert::render_checks
