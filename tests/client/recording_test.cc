// The recording writer (client/recording.h) on a made-up two-step episode:
// the folder name, one PNG frame per step, and trajectory.json's fields.
#include "embert/client/recording.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <unistd.h>

#include "nlohmann/json.hpp"

namespace embert::client {
namespace {

namespace fs = std::filesystem;

EpisodeRunResult TwoSteps() {
  EpisodeRunResult r;
  r.task = "valid_seen/pick_x/trial_1";
  r.annotation = 2;
  r.task_type = "pick_and_place_simple";
  r.goal = "put the apple away";
  r.instructions = {"go to the table", "pick up the apple"};
  r.steps = 1;
  r.expert_steps = 1;
  r.end_reason = "stop";
  StepRecord a;
  a.step = 0;
  a.action = "PickupObject";
  a.interaction = true;
  a.view = 0;
  a.detection = 3;
  a.box = {10, 20, 30, 40};
  a.object_prob = 0.5f;
  a.revisions = {"obstacle:other_action"};
  a.success = false;
  a.failure = "not_visible: too far";
  StepRecord b;
  b.step = 1;
  b.action = "Stop";
  b.success = true;
  b.instruction_index = 1;
  r.trajectory = {a, b};
  return r;
}

// a fresh folder under the test's temporary directory
fs::path TempDir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / (name + "-" + std::to_string(getpid()));
  fs::remove_all(d);
  return d;
}

TEST(EpisodeFolderName, TurnsSlashesIntoDoubleUnderscores) {
  EXPECT_EQ(EpisodeFolderName("valid_seen/a/trial_1", 2), "valid_seen__a__trial_1__ann2");
  EXPECT_EQ(EpisodeFolderName("generated/train/7", 0), "generated__train__7__ann0");
}

TEST(WriteRecording, OnePngFramePerStepAndTheTrajectory) {
  const fs::path root = TempDir("embert-recording");
  absl::StatusOr<RecordingInfo> info = WriteRecording(root.string(), TwoSteps(), "model", RecordFormat::kPng);
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_EQ(info->dir, (root / "valid_seen__pick_x__trial_1__ann2").string());
  EXPECT_TRUE(info->video.empty());
  EXPECT_EQ(info->frames, 2);
  for (const char* name : {"000000.png", "000001.png"}) {
    std::ifstream f(fs::path(info->frames_dir) / name, std::ios::binary);
    std::string head(8, '\0');
    ASSERT_TRUE(f.read(head.data(), 8)) << name;
    EXPECT_EQ(head, "\x89PNG\r\n\x1a\n") << name;
  }
  std::ifstream t(fs::path(info->dir) / "trajectory.json");
  const nlohmann::json j = nlohmann::json::parse(t, nullptr, false);
  ASSERT_FALSE(j.is_discarded());
  EXPECT_EQ(j["task"], "valid_seen/pick_x/trial_1");
  EXPECT_EQ(j["agent"], "model");
  EXPECT_EQ(j["instructions"].size(), 2u);
  ASSERT_EQ(j["trajectory"].size(), 2u);
  const nlohmann::json& s0 = j["trajectory"][0];
  EXPECT_EQ(s0["action"], "PickupObject");
  EXPECT_EQ(s0["detection"], 3);
  EXPECT_EQ(s0["box"], nlohmann::json({10.0, 20.0, 30.0, 40.0}));
  EXPECT_EQ(s0["revisions"], nlohmann::json({"obstacle:other_action"}));
  EXPECT_EQ(s0["failure"], "not_visible: too far");
  EXPECT_EQ(s0["success"], false);
  EXPECT_EQ(j["trajectory"][1]["instruction_index"], 1);
  fs::remove_all(root);
}

TEST(WriteRecording, NamesTheFolderItCannotCreate) {
  const fs::path root = TempDir("embert-recording-file");
  fs::create_directories(root.parent_path());
  std::ofstream(root.string()) << "a file, not a folder";
  absl::StatusOr<RecordingInfo> info = WriteRecording(root.string(), TwoSteps(), "model", RecordFormat::kPng);
  EXPECT_EQ(info.status().code(), absl::StatusCode::kInternal);
  EXPECT_NE(info.status().message().find(root.string()), std::string::npos) << info.status();
  fs::remove(root);
}

}  // namespace
}  // namespace embert::client
