#include "embert/server/convert.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "embert/client/random_panorama.h"

namespace embert::server {
namespace {

TEST(ConvertTest, EveryAlfredActionHasAnEnumValue) {
  std::vector<std::string> names = model::ModelConfig::AlfredActions();
  ASSERT_EQ(names.size(), 13u);
  for (size_t i = 0; i < names.size(); ++i) {
    // the enum numbers follow the released model's action order, from 1
    EXPECT_EQ(ActionFromName(names[i]), static_cast<v1::Action>(i + 1)) << names[i];
  }
  EXPECT_EQ(ActionFromName("Teleport"), v1::ACTION_UNSPECIFIED);
  EXPECT_EQ(ActionFromName(""), v1::ACTION_UNSPECIFIED);
}

TEST(ConvertTest, StepOutputBecomesResponse) {
  std::mt19937_64 rng(4);
  client::PanoramaShape shape;
  shape.feature_dim = 3;
  v1::Panorama p = client::RandomPanorama(shape, rng, /*full=*/true);
  model::ModelConfig config;
  config.actions = model::ModelConfig::AlfredActions();
  model::StepOutput out;
  out.step = 7;
  out.action = 5;  // PickupObject
  out.action_probs.assign(13, 1.0f / 13);
  out.action_logits.assign(13, 0.5f);
  out.object = {0, 3, 0.25f};
  out.navigation_target = {2, 1, 0.5f};
  out.receptacle = {-1, -1, 0.0f};
  out.instruction_index = 1;
  out.advanced = true;
  out.next_instruction_prob = 0.9f;
  out.state.assign(4, 2.0f);
  std::vector<std::string> instructions = {"a", "b", "stop."};
  // the policy's decision: the network's step, then a revision to another object
  policy::Decision d;
  d.step = 9;
  d.action = 5;
  d.object = {0, 3, 0.25f};
  d.instruction_index = 1;
  d.next_instruction = 2;
  d.revisions.push_back({"object_grounding", "other_object", 5, {0, 1, 0.5f}});

  v1::StepResponse r;
  StepOutputToResponse(out, d, p, config, instructions, /*include_tensors=*/false, &r);
  EXPECT_EQ(r.step(), 9u);
  ASSERT_EQ(r.revisions_size(), 1);
  EXPECT_EQ(r.revisions(0).rule(), "object_grounding");
  EXPECT_EQ(r.revisions(0).detail(), "other_object");
  EXPECT_EQ(r.revisions(0).action(), v1::ACTION_PICKUP_OBJECT);
  EXPECT_EQ(r.revisions(0).object().detection(), 1u);
  EXPECT_EQ(r.revisions(0).object().box().x1(), p.views(0).detections(1).box().x1());
  EXPECT_EQ(r.action(), v1::ACTION_PICKUP_OBJECT);
  EXPECT_EQ(r.action_name(), "PickupObject");
  EXPECT_EQ(r.action_probs_size(), 13);
  ASSERT_TRUE(r.has_object());
  EXPECT_EQ(r.object().view(), 0u);
  EXPECT_EQ(r.object().detection(), 3u);
  EXPECT_EQ(r.object().box().x1(), p.views(0).detections(3).box().x1());
  ASSERT_TRUE(r.has_navigation_target());
  EXPECT_EQ(r.navigation_target().view(), 2u);
  EXPECT_FALSE(r.has_receptacle());
  EXPECT_EQ(r.instruction(), "b");
  EXPECT_TRUE(r.advanced());
  EXPECT_EQ(r.action_logits_size(), 0);
  EXPECT_EQ(r.state_size(), 0);

  v1::StepResponse t;
  StepOutputToResponse(out, d, p, config, instructions, /*include_tensors=*/true, &t);
  EXPECT_EQ(t.action_logits_size(), 13);
  EXPECT_EQ(t.state_size(), 4);
}

}  // namespace
}  // namespace embert::server
