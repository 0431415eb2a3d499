#include "embert/model/config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"

namespace embert::model {
namespace {

using ::testing::HasSubstr;

TEST(ModelConfigTest, EmptyObjectGivesFullSizeDefaults) {
  auto c = ParseModelConfig("{}");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->hidden_size, 768);
  EXPECT_EQ(c->num_hidden_layers, 12);
  EXPECT_EQ(c->total_objects(), 90);
  EXPECT_EQ(c->num_actions(), 13);
  EXPECT_EQ(c->actions.back(), "Stop");
  EXPECT_EQ(c->object_feature_dim(), 2048 + 8);
  EXPECT_EQ(c->object_heading, ObjectHeading::kWorld);  // as released
}

TEST(ModelConfigTest, ObjectHeadingIsWorldOrAgent) {
  auto agent = ParseModelConfig(R"({"object_heading": "agent"})");
  ASSERT_TRUE(agent.ok()) << agent.status();
  EXPECT_EQ(agent->object_heading, ObjectHeading::kAgent);
  auto back = ParseModelConfig(ModelConfigToJson(*agent));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->object_heading, ObjectHeading::kAgent);
  auto world = ParseModelConfig(R"({"object_heading": "world"})");
  ASSERT_TRUE(world.ok()) << world.status();
  EXPECT_EQ(world->object_heading, ObjectHeading::kWorld);

  for (const char* text : {R"({"object_heading": "north"})", R"({"object_heading": 1})"}) {
    auto bad = ParseModelConfig(text);
    ASSERT_FALSE(bad.ok()) << text;
    EXPECT_THAT(bad.status().message(), HasSubstr("'object_heading'"));
    EXPECT_THAT(bad.status().message(), HasSubstr(R"("world" or "agent")"));
  }
}

// the switches that change the model's maths: off as released, on by the key, kept through
// ModelConfigToJson, refused by name when not a boolean
TEST(ModelConfigTest, ModelSwitchesAreBooleans) {
  for (auto [key, field] : {std::pair<const char*, bool ModelConfig::*>{
                                "decoder_mask_empty_memory", &ModelConfig::decoder_mask_empty_memory},
                            {"actor_reads_target", &ModelConfig::actor_reads_target}}) {
    SCOPED_TRACE(key);
    auto c = ParseModelConfig("{}");
    ASSERT_TRUE(c.ok()) << c.status();
    EXPECT_FALSE((*c).*field);  // as released
    auto on = ParseModelConfig(absl::StrCat(R"({")", key, R"(": true})"));
    ASSERT_TRUE(on.ok()) << on.status();
    EXPECT_TRUE((*on).*field);
    auto back = ParseModelConfig(ModelConfigToJson(*on));
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_TRUE((*back).*field);
    auto bad = ParseModelConfig(absl::StrCat(R"({")", key, R"(": "yes"})"));
    ASSERT_FALSE(bad.ok());
    EXPECT_THAT(bad.status().message(), HasSubstr(absl::StrCat("'", key, "' must be a boolean")));
  }
}

TEST(ModelConfigTest, RoundTripsThroughJson) {
  ModelConfig c;
  c.actions = ModelConfig::AlfredActions();
  c.hidden_size = 64;
  c.num_attention_heads = 4;
  c.objects_per_view = {8, 4, 4, 4};
  c.decoder_mem_len = 8;
  auto back = ParseModelConfig(ModelConfigToJson(c));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->hidden_size, 64);
  EXPECT_EQ(back->objects_per_view[1], 4);
  EXPECT_EQ(back->decoder_mem_len, 8);
  EXPECT_EQ(back->actions, c.actions);
}

TEST(ModelConfigTest, ErrorsNameTheKeyAndTheLimit) {
  auto bad = ParseModelConfig(R"({"hidden_size": 0})");
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(bad.status().message(), HasSubstr("'hidden_size'"));
  EXPECT_THAT(bad.status().message(), HasSubstr("[1, 8192]"));

  auto unknown = ParseModelConfig(R"({"hiden_size": 64})");
  ASSERT_FALSE(unknown.ok());
  EXPECT_THAT(unknown.status().message(), HasSubstr("unknown key 'hiden_size'"));

  auto type = ParseModelConfig(R"({"decoder_mem_len": "200"})");
  ASSERT_FALSE(type.ok());
  EXPECT_THAT(type.status().message(), HasSubstr("must be an integer"));

  auto views = ParseModelConfig(R"({"objects_per_view": [36, 18, 18]})");
  ASSERT_FALSE(views.ok());
  EXPECT_THAT(views.status().message(), HasSubstr("objects_per_view"));
}

TEST(ModelConfigTest, CrossFieldRules) {
  auto heads = ParseModelConfig(R"({"hidden_size": 100, "num_attention_heads": 12})");
  ASSERT_FALSE(heads.ok());
  EXPECT_THAT(heads.status().message(), HasSubstr("divisible"));
}

TEST(ModelConfigTest, TagClassNamesMatchTheTagsAndTheTargetsAreAmongThem) {
  auto named = ParseModelConfig(R"({"object_tags": 3, "object_tag_classes": ["", "Apple", "Sink"],
      "object_tag_targets": {"PickupObject": ["Apple"], "PutObject": ["Sink"]}})");
  ASSERT_TRUE(named.ok()) << named.status();
  EXPECT_EQ(named->object_tag_classes, (std::vector<std::string>{"", "Apple", "Sink"}));
  EXPECT_EQ(named->object_tag_targets.at("PickupObject"), (std::vector<std::string>{"Apple"}));
  EXPECT_EQ(named->object_tag_targets.at("PutObject"), (std::vector<std::string>{"Sink"}));
  auto back = ParseModelConfig(ModelConfigToJson(*named));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->object_tag_classes, named->object_tag_classes);
  EXPECT_EQ(back->object_tag_targets, named->object_tag_targets);
  auto unnamed = ParseModelConfig(R"({"object_tags": 3})");
  ASSERT_TRUE(unnamed.ok());
  EXPECT_TRUE(unnamed->object_tag_classes.empty());
  EXPECT_TRUE(ParseModelConfig(ModelConfigToJson(*unnamed)).ok());

  auto count = ParseModelConfig(R"({"object_tags": 2, "object_tag_classes": ["Apple"]})");
  ASSERT_FALSE(count.ok());
  EXPECT_THAT(count.status().message(), HasSubstr("'object_tag_classes' has 1 names, 'object_tags' is 2"));
  auto stranger = ParseModelConfig(R"({"object_tags": 1, "object_tag_classes": ["Apple"],
      "object_tag_targets": {"PickupObject": ["Mug"]}})");
  ASSERT_FALSE(stranger.ok());
  EXPECT_THAT(
      stranger.status().message(),
      HasSubstr("'object_tag_targets.PickupObject' names 'Mug', which is not one of 'object_tag_classes'"));
  auto action = ParseModelConfig(R"({"object_tags": 1, "object_tag_classes": ["Apple"],
      "object_tag_targets": {"Eat": ["Apple"]}})");
  ASSERT_FALSE(action.ok());
  EXPECT_THAT(action.status().message(),
              HasSubstr("'object_tag_targets' has 'Eat', which is not one of 'actions'"));
  auto type = ParseModelConfig(R"({"object_tags": 1, "object_tag_classes": [1]})");
  ASSERT_FALSE(type.ok());
  EXPECT_THAT(type.status().message(), HasSubstr("'object_tag_classes' must hold strings"));
  auto list = ParseModelConfig(R"({"object_tag_targets": ["Apple"]})");
  ASSERT_FALSE(list.ok());
  EXPECT_THAT(list.status().message(), HasSubstr("'object_tag_targets' must be an object"));
  auto scalar = ParseModelConfig(R"({"object_tag_targets": {"PickupObject": "Apple"}})");
  ASSERT_FALSE(scalar.ok());
  EXPECT_THAT(scalar.status().message(),
              HasSubstr("'object_tag_targets.PickupObject' must be an array of strings"));
}

TEST(ModelConfigTest, RejectsMalformedJson) {
  EXPECT_FALSE(ParseModelConfig("{").ok());
  EXPECT_FALSE(ParseModelConfig("[1,2]").ok());
  EXPECT_EQ(LoadModelConfig("/nonexistent/config.json").status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace embert::model
