#include "embert/server/validate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "embert/client/random_panorama.h"

namespace embert::server {
namespace {

model::ModelConfig SmallModel() {
  model::ModelConfig m;
  m.actions = model::ModelConfig::AlfredActions();
  m.visual_feature_dim = 8;
  m.objects_per_view = {4, 2, 2, 2};
  return m;
}

class ValidateTest : public ::testing::Test {
 protected:
  ValidateTest() : rng_(7) {
    config_.model_dir = std::string("model");
    client::PanoramaShape shape;
    shape.feature_dim = model_.visual_feature_dim;
    shape.max_per_view = model_.objects_per_view;
    request_.set_session_id(std::string(16, 'a') + std::string(16, '0'));
    *request_.mutable_panorama() = client::RandomPanorama(shape, rng_, /*full=*/true);
  }

  // the error of the current request, which must name every piece of `expect`
  void ExpectInvalid(std::initializer_list<const char*> expect) {
    absl::Status s = ValidateStepRequest(request_, config_, model_);
    ASSERT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
    for (const char* e : expect) {
      EXPECT_NE(s.message().find(e), absl::string_view::npos) << s.message() << " lacks " << e;
    }
  }

  v1::Detection* Det(int v, int d) {
    return request_.mutable_panorama()->mutable_views(v)->mutable_detections(d);
  }

  std::mt19937_64 rng_;
  ServerConfig config_;
  model::ModelConfig model_ = SmallModel();
  v1::StepRequest request_;
};

TEST_F(ValidateTest, RandomPanoramasAreValid) {
  EXPECT_TRUE(ValidateStepRequest(request_, config_, model_).ok());
  client::PanoramaShape shape;
  shape.feature_dim = model_.visual_feature_dim;
  shape.max_per_view = model_.objects_per_view;
  for (int i = 0; i < 50; ++i) {
    EXPECT_TRUE(ValidatePanorama(client::RandomPanorama(shape, rng_), model_).ok());
  }
}

TEST_F(ValidateTest, SessionId) {
  request_.set_session_id("0123456789ABCDEF0123456789abcdef");
  ExpectInvalid({"session_id", "32 lower-case hex digits"});
  request_.set_session_id("abc");
  ExpectInvalid({"session_id = \"abc\" is not 32"});
  // a long or NUL-laden id is cut and escaped, never echoed whole
  request_.set_session_id(std::string(1 << 20, 'a'));
  const std::string cut = "session_id = \"" + std::string(64, 'a') + "...\" (1048576 bytes)";
  ExpectInvalid({cut.c_str()});
  request_.set_session_id(std::string("ab\0\n\xff", 5));
  ExpectInvalid({"session_id = \"ab\\x00\\n\\xff\""});
  EXPECT_LT(ValidateStepRequest(request_, config_, model_).message().size(), 200u);
}

TEST_F(ValidateTest, PolicyNamesAndOptionsAreShortPrintableAscii) {
  v1::CreateSessionRequest r;
  r.set_goal("put the apple in the fridge.");
  r.add_instructions("go to the fridge.");
  (*r.mutable_options()->mutable_policy_options())["loop_escape"] = "off";
  r.mutable_options()->set_policy("guided");
  EXPECT_TRUE(ValidateCreateSession(r, config_).ok());
  auto expect = [&](const std::string& says) {
    absl::Status s = ValidateCreateSession(r, config_);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << says;
    EXPECT_NE(s.message().find(says), absl::string_view::npos) << s.message() << " lacks " << says;
    EXPECT_LT(s.message().size(), 200u) << s.message();
  };
  r.mutable_options()->set_policy(std::string(1 << 20, 'p'));
  expect("options.policy = \"pppp");
  r.mutable_options()->set_policy("guided");
  (*r.mutable_options()->mutable_policy_options())["loop_escape"] = std::string("o\0ff", 4);
  expect("options.policy_options[loop_escape] = \"o\\x00ff\" is not 1 to 64 printable ASCII bytes");
  r.mutable_options()->mutable_policy_options()->clear();
  (*r.mutable_options()->mutable_policy_options())[std::string(100000, 'k')] = "on";
  expect("(100000 bytes) is not 1 to 64 printable ASCII bytes");
}

TEST_F(ValidateTest, ViewCountAndDetectionsPerView) {
  request_.mutable_panorama()->mutable_views()->RemoveLast();
  ExpectInvalid({"panorama.views has 3 views", "exactly 4"});
  request_.mutable_panorama()->add_views();
  request_.mutable_panorama()->add_views();
  ExpectInvalid({"panorama.views has 5 views"});
  request_.mutable_panorama()->mutable_views()->RemoveLast();
  *request_.mutable_panorama()->mutable_views(1)->add_detections() = *Det(1, 0);
  ExpectInvalid({"panorama.views[1].detections has 3 entries", "limit for this view is 2"});
  request_.clear_panorama();
  ExpectInvalid({"panorama is missing"});
}

TEST_F(ValidateTest, FrameSizeAndPose) {
  request_.mutable_panorama()->set_width(640);
  ExpectInvalid({"panorama.width = 640", "image_width 300"});
  request_.mutable_panorama()->set_width(4294967295u);  // shown unsigned, never narrowed to int
  ExpectInvalid({"panorama.width = 4294967295 differs", "image_width 300"});
  request_.mutable_panorama()->set_width(0);
  EXPECT_TRUE(ValidateStepRequest(request_, config_, model_).ok());
  request_.mutable_panorama()->set_height(299);
  ExpectInvalid({"panorama.height = 299"});
  request_.mutable_panorama()->set_height(300);
  request_.mutable_panorama()->set_camera_horizon_deg(75);
  ExpectInvalid({"panorama.camera_horizon_deg = 75", "[-30, 60]"});
  request_.mutable_panorama()->set_camera_horizon_deg(0);
  request_.mutable_panorama()->set_agent_yaw_deg(std::numeric_limits<float>::quiet_NaN());
  ExpectInvalid({"panorama.agent_yaw_deg", "not finite"});
}

TEST_F(ValidateTest, Boxes) {
  Det(0, 1)->mutable_box()->set_x2(301);
  ExpectInvalid({"panorama.views[0].detections[1].box.x2 = 301", ", 300]"});
  Det(0, 1)->mutable_box()->set_x1(50);
  Det(0, 1)->mutable_box()->set_x2(40);
  ExpectInvalid({"box.x2 = 40 is outside [50, 300]"});
  Det(0, 1)->mutable_box()->set_x2(60);
  Det(2, 0)->mutable_box()->set_y1(-1);
  ExpectInvalid({"panorama.views[2].detections[0].box.y1 = -1 is outside [0, 300]"});
  Det(2, 0)->mutable_box()->set_y1(std::numeric_limits<float>::infinity());
  ExpectInvalid({"box.y1 = inf is not finite"});
  Det(2, 0)->clear_box();
  ExpectInvalid({"panorama.views[2].detections[0].box is missing"});
}

TEST_F(ValidateTest, ScoresFeaturesAndMasks) {
  Det(3, 1)->set_score(1.5f);
  ExpectInvalid({"panorama.views[3].detections[1].score = 1.5 is outside [0, 1]"});
  Det(3, 1)->set_score(1.0f);
  Det(1, 0)->add_features(0.5f);
  ExpectInvalid({"panorama.views[1].detections[0].features has 9 values", "visual_feature_dim is 8"});
  Det(1, 0)->mutable_features()->RemoveLast();
  Det(1, 0)->set_features(3, std::nanf(""));
  ExpectInvalid({"detections[0].features[3] = nan is not finite"});
  // finite but huge: it overflowed the network into NaN outputs and memory
  Det(1, 0)->set_features(3, 1e20f);
  ExpectInvalid({"detections[0].features[3] = 1e+20 is outside [-10000, 10000]"});
  Det(1, 0)->set_features(3, -10000.5f);
  ExpectInvalid({"detections[0].features[3] = -10000.5 is outside [-10000, 10000]"});
  Det(1, 0)->set_features(3, -10000.0f);
  EXPECT_TRUE(ValidateStepRequest(request_, config_, model_).ok());
  Det(1, 0)->set_features(3, 0.0f);
  EXPECT_TRUE(ValidateStepRequest(request_, config_, model_).ok());
  Det(0, 0)->mutable_mask()->add_rle(5);
  ExpectInvalid({"mask.rle has 3 values"});
  Det(0, 0)->mutable_mask()->Clear();
  for (uint32_t x : {100u, 10u, 105u, 3u}) Det(0, 0)->mutable_mask()->add_rle(x);
  ExpectInvalid({"mask.rle[2] = 105 overlaps"});
  Det(0, 0)->mutable_mask()->Clear();
  for (uint32_t x : {89999u, 2u}) Det(0, 0)->mutable_mask()->add_rle(x);
  ExpectInvalid({"ends at 90001", "90000 pixels"});
}

TEST_F(ValidateTest, LastActionResultAndSize) {
  request_.mutable_last_action_result()->set_action(static_cast<v1::Action>(99));
  ExpectInvalid({"last_action_result.action = 99"});
  request_.mutable_last_action_result()->set_action(v1::ACTION_PICKUP_OBJECT);
  EXPECT_TRUE(ValidateStepRequest(request_, config_, model_).ok());
  config_.max_message_bytes = 200;
  ExpectInvalid({"request size", "exceeds max_message_bytes 200"});
}

TEST(ValidateCreateSessionTest, CountsAndLengths) {
  ServerConfig c;
  c.max_goal_chars = 10;
  c.max_instructions = 2;
  c.max_instruction_chars = 5;
  v1::CreateSessionRequest r;
  r.set_goal("goal");
  r.add_instructions("walk.");
  EXPECT_TRUE(ValidateCreateSession(r, c).ok());
  auto expect = [&](const char* piece) {
    absl::Status s = ValidateCreateSession(r, c);
    ASSERT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(s.message().find(piece), absl::string_view::npos) << s.message();
  };
  r.set_goal("");
  expect("goal is empty");
  r.set_goal("a much too long goal");
  expect("goal has 20 chars; the limit is 10");
  r.set_goal("goal");
  r.add_instructions("turn.");
  r.add_instructions("stop.");
  expect("instructions has 3 entries; it must have 1 to 2");
  r.clear_instructions();
  expect("instructions has 0 entries");
  r.add_instructions("go left now");
  expect("instructions[0] has 11 chars; it must have 1 to 5");
  r.set_instructions(0, "");
  expect("instructions[0] has 0 chars");
  r.set_instructions(0, "go.");
  r.mutable_options()->set_idle_timeout_s(100000);
  expect("options.idle_timeout_s = 100000 exceeds the server's idle_timeout_s 600");
}

}  // namespace
}  // namespace embert::server
