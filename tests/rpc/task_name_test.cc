// Task names as every command takes them: ALFRED refs, procedural tasks and
// paths (a trial folder or its traj_data.json), and the errors for the rest.
#include "embert/rpc/task_name.h"

#include <filesystem>
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace embert::rpc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

TEST(ParseTaskName, AlfredRef) {
  absl::StatusOr<TaskName> t = ParseTaskName("--task", "valid_seen/pick_and_place_simple-Apple-1/trial_T1");
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_FALSE(t->generated);
  EXPECT_EQ(t->ref, "valid_seen/pick_and_place_simple-Apple-1/trial_T1");
  EXPECT_EQ(t->split, "valid_seen");
  EXPECT_EQ(t->trial_dir, "");
  EXPECT_EQ(t->TrajDataPath("/data/alfred"),
            "/data/alfred/json_2.1.0/valid_seen/pick_and_place_simple-Apple-1/trial_T1/traj_data.json");
}

TEST(ParseTaskName, GeneratedTasks) {
  absl::StatusOr<TaskName> t = ParseTaskName("--task", "generated/valid_unseen/42");
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_TRUE(t->generated);
  EXPECT_EQ(t->split, "valid_unseen");
  EXPECT_EQ(t->seed, 42u);
  EXPECT_EQ(t->task_type, "");
  EXPECT_EQ(t->ref, "generated/valid_unseen/42");
  t = ParseTaskName("--task", "generated/train/007/pick_heat_then_place_in_recep");
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(t->seed, 7u);
  EXPECT_EQ(t->task_type, "pick_heat_then_place_in_recep");
  EXPECT_EQ(t->ref, "generated/train/7/pick_heat_then_place_in_recep");
}

TEST(ParseTaskName, PathsNameTheSameTaskAsTheirLastThreeFolders) {
  const fs::path root = fs::path(::testing::TempDir()) / "task_name_test" / "json_2.1.0";
  const fs::path trial = root / "valid_seen" / "look_at_obj-Box-2" / "trial_T9";
  fs::create_directories(trial);
  std::ofstream(trial / "traj_data.json") << "{}";
  for (const std::string& given :
       {trial.string(), trial.string() + "/", (trial / "traj_data.json").string()}) {
    absl::StatusOr<TaskName> t = ParseTaskName("--task", given);
    ASSERT_TRUE(t.ok()) << given << ": " << t.status();
    EXPECT_FALSE(t->generated);
    EXPECT_EQ(t->ref, "valid_seen/look_at_obj-Box-2/trial_T9") << given;
    EXPECT_EQ(t->split, "valid_seen");
    EXPECT_EQ(t->trial_dir, trial.string());
    EXPECT_EQ(t->TrajDataPath("/elsewhere"), (trial / "traj_data.json").string());
  }
  // relative to the working directory
  const fs::path cwd = fs::current_path();
  fs::current_path(root);
  absl::StatusOr<TaskName> t = ParseTaskName("--task", "valid_seen/look_at_obj-Box-2/trial_T9");
  fs::current_path(cwd);
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(t->trial_dir, trial.string());
  EXPECT_EQ(t->ref, "valid_seen/look_at_obj-Box-2/trial_T9");
}

TEST(ParseTaskName, ErrorsNameTheFieldTheValueAndTheForms) {
  absl::StatusOr<TaskName> t = ParseTaskName("--task", "valid_seen/only-two");
  ASSERT_EQ(t.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(t.status().message(),
            "--task = \"valid_seen/only-two\" is not <split>/<task>/<trial>, "
            "generated/<split>/<seed>[/<task_type>], or the path of a trial folder or its traj_data.json");
  for (const char* bad : {"generated/train", "generated/train/x", "generated/train/1/a/b", "generated//1",
                          "a/../b", "a//b", ""}) {
    EXPECT_EQ(ParseTaskName("--task", bad).status().code(), absl::StatusCode::kInvalidArgument) << bad;
  }
  t = ParseTaskName("--task", "/no/such/trial");
  ASSERT_EQ(t.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(t.status().message(), HasSubstr("\"/no/such/trial\": no traj_data.json there"));
  EXPECT_EQ(ParseTaskName("--task", "./x/traj_data.json").status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace embert::rpc
