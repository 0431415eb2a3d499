// The training shard writer and the manifest (embert/datagen): two made-up
// trajectories laid out as the format says (docs/training.md) and read back
// with the safetensors reader; the next-instruction labels; a manifest of
// another run refused. No rendering, no daemons.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "embert/datagen/manifest.h"
#include "embert/datagen/shard.h"
#include "embert/model/safetensors.h"

namespace embert::datagen {
namespace {

// `steps` steps, step s with s % 3 detections in the front view and one in the back view
TrajectoryRecord Made(const std::string& name, int steps) {
  TrajectoryRecord t;
  t.name = name;
  t.task_type = "pick_and_place_simple";
  t.scene = 7;
  t.annotations = {{"goal " + name, {"a", "b"}}};
  for (int s = 0; s < steps; ++s) {
    const int front = s % 3;
    t.view_counts.insert(t.view_counts.end(), {static_cast<uint8_t>(front), 0, 1, 0});
    for (int d = 0; d < front + 1; ++d) {
      t.features.insert(t.features.end(), kFeatureDim, model::FloatToHalf(0.5f * static_cast<float>(s)));
      t.box.insert(t.box.end(), {1, 2, 3, 4});
      t.area.push_back(10 * s + d);
      t.cls.push_back(static_cast<uint8_t>(d));
    }
    t.action.push_back(static_cast<uint8_t>(s));
    t.executed.push_back(static_cast<uint8_t>(s + 1));
    t.object.push_back(static_cast<int16_t>(front - 1));
    t.nav_object.push_back(-1);
    t.receptacle.push_back(-1);
    t.instr.push_back(static_cast<int16_t>(s / 2));
    t.yaw_deg.push_back(90.0f);
    t.horizon_deg.push_back(30.0f);
  }
  SetInstructionEnds(&t);
  return t;
}

template <typename T>
std::vector<T> Values(const model::SafetensorsFile& f, const char* name) {
  const model::TensorInfo* t = f.Find(name);
  if (t == nullptr) return {};
  std::vector<T> v(static_cast<size_t>(t->end - t->begin) / sizeof(T));
  std::memcpy(v.data(), t->data, v.size() * sizeof(T));
  return v;
}

TEST(SetInstructionEnds, MarksTheLastStepOfEachInstruction) {
  TrajectoryRecord t;
  t.instr = {0, 0, 1, 1, 1, 3, 3};
  SetInstructionEnds(&t);
  EXPECT_EQ(t.instr_end, (std::vector<uint8_t>{0, 1, 0, 0, 1, 0, 0}));
}

TEST(SceneNumber, OfFloorPlansOnly) {
  EXPECT_EQ(SceneNumber("FloorPlan26"), 26);
  EXPECT_EQ(SceneNumber("FloorPlan"), -1);
  EXPECT_EQ(SceneNumber("Kitchen3"), -1);
}

TEST(ShardBuilder, LaysTheTrajectoriesOutAsTheFormatSays) {
  ShardBuilder shard;
  shard.Add(Made("a/t1", 3));  // 1 + 2 + 3 detections
  shard.Add(Made("b/t2", 2));  // 1 + 2
  EXPECT_EQ(shard.trajectories(), 2);
  EXPECT_EQ(shard.steps(), 5);
  EXPECT_EQ(shard.detections(), 9);
  auto file = model::SafetensorsFile::FromBytes(shard.Serialize());
  ASSERT_TRUE(file.ok()) << file.status();
  const model::SafetensorsFile& f = **file;
  EXPECT_EQ(f.metadata().at("format"), "embert-datagen-1");
  EXPECT_NE(f.metadata().at("trajectories").find("\"name\":\"b/t2\""), std::string::npos);
  EXPECT_EQ(Values<int32_t>(f, "traj_steps"), (std::vector<int32_t>{0, 3, 5}));
  EXPECT_EQ(Values<int32_t>(f, "step_dets"), (std::vector<int32_t>{0, 1, 3, 6, 7, 9}));
  EXPECT_EQ(Values<uint8_t>(f, "step_executed_action"), (std::vector<uint8_t>{1, 2, 3, 1, 2}));
  EXPECT_EQ(Values<uint8_t>(f, "step_instr_end"), (std::vector<uint8_t>{0, 1, 0, 0, 0}));
  EXPECT_EQ(Values<int32_t>(f, "det_area"), (std::vector<int32_t>{0, 10, 11, 20, 21, 22, 0, 10, 11}));
  const model::TensorInfo* features = f.Find("det_features");
  ASSERT_NE(features, nullptr);
  EXPECT_EQ(features->shape, (std::vector<int64_t>{9, kFeatureDim}));
  for (const char* name :
       {"step_view_counts", "step_action", "step_object", "step_nav_object", "step_receptacle", "step_instr",
        "step_agent_yaw_deg", "step_horizon_deg", "det_box", "det_class"}) {
    EXPECT_NE(f.Find(name), nullptr) << name;
  }
}

ManifestParams Params(int shard_size) {
  ManifestParams p;
  p.split = "train";
  p.shard_size = shard_size;
  p.selected = 5;
  p.stride = 2;
  p.policy = {{"model", "models/x"}, {"beta", 0.5}, {"seed", 1}, {"preset", "embert"}};
  return p;
}

TEST(Manifest, ResumesItsOwnRunAndRefusesAnother) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("embert-manifest-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  Manifest m(Params(2));
  m.Finish(0, {{"file", ShardFile(0)}, {"index", 0}}, {{{"task", "x"}, {"reason", "why"}, {"shard", 0}}});
  ASSERT_TRUE(WriteAtomically(dir / "manifest.json", m.Text()).ok());
  ASSERT_TRUE(WriteAtomically(dir / ShardFile(0), "bytes").ok());
  Manifest same(Params(2));
  ASSERT_TRUE(same.Resume(dir / "manifest.json").ok());
  EXPECT_TRUE(same.Done(0, dir));
  EXPECT_FALSE(same.Done(1, dir));
  EXPECT_EQ(same.Text(), m.Text());
  Manifest other(Params(3));
  absl::Status s = other.Resume(dir / "manifest.json");
  EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(s.message().find("\"shard_size\" is 2, this run's is 3"), std::string::npos) << s;
  std::ofstream(dir / "manifest.json") << "[1, 2]";
  EXPECT_EQ(Manifest(Params(2)).Resume(dir / "manifest.json").code(), absl::StatusCode::kFailedPrecondition);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace embert::datagen
