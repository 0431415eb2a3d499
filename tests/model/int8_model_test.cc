// The model under weights = int8 (embert/model/model.h, LoadOptions) against the same weights in
// fp32: the shipped small model and the full-size random model of the parity fixture, episode by
// episode with the int8 session teacher-forced on the fp32 choices, logits within a stated bound;
// a folder of int8 weights (python -m embert.quantize) equal to quantising at load, bit for bit;
// and the loader's refusals of int8 folders it cannot run.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "embert/model/model.h"
#include "embert/model/safetensors.h"
#include "folder_copy.h"

namespace embert::model {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::string Env(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr ? v : "";
}

// a panorama of random detections, filled up to `per_view` a view; features >= 0 like
// the simulator's perception features
struct Panorama {
  std::vector<float> features;
  std::vector<DetectionInput> dets[kNumViews];
  StepInput in;
};

void MakePanorama(const ModelConfig& c, std::mt19937* rng, Panorama* p) {
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::normal_distribution<float> n(0.0f, 1.0f);
  p->features.resize(static_cast<size_t>(c.total_objects()) * c.visual_feature_dim);
  for (float& f : p->features) f = std::max(0.0f, n(*rng));
  for (int v = 0, slot = 0; v < kNumViews; ++v) {
    p->dets[v].clear();
    const int count = 1 + static_cast<int>(u(*rng) * static_cast<float>(c.objects_per_view[v] - 1));
    for (int i = 0; i < count; ++i) {
      DetectionInput d;
      d.x1 = u(*rng) * 200, d.y1 = u(*rng) * 200;
      d.x2 = d.x1 + 5 + u(*rng) * 95, d.y2 = d.y1 + 5 + u(*rng) * 95;
      d.score = 0.9f;
      d.features = p->features.data() + static_cast<size_t>(slot + i) * c.visual_feature_dim;
      p->dets[v].push_back(d);
    }
    p->in.views[v].detections = p->dets[v];
    slot += c.objects_per_view[v];
  }
  p->in.agent_yaw_deg = 90.0f * static_cast<float>(static_cast<int>(u(*rng) * 4));
  p->in.camera_horizon_deg = 30;
}

struct Agreement {
  double action = 0, object = 0, next = 0;  // max |int8 - fp32| of the logits
  double action_range = 0;                  // max over steps of max - min of the fp32 action logits
  int steps = 0, same_action = 0;
};

double MaxDiff(const std::vector<float>& a, const std::vector<float>& b) {
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::isinf(a[i]) || std::isinf(b[i])) {
      EXPECT_EQ(a[i], b[i]) << "slot " << i << ": a padded slot in one model only";
      continue;
    }
    m = std::max(m, std::fabs(static_cast<double>(a[i]) - b[i]));
  }
  return m;
}

// `steps` steps of one episode on both models; the int8 session is told the fp32 session's
// action and instruction after each step, so both read the same history
Agreement RunBoth(const Model& fp32, const Model& int8, int steps, unsigned seed) {
  const ModelConfig& c = fp32.config();
  const std::string goal = "Put a washed apple in the fridge.";
  const std::vector<std::string> ins = {"Turn left and walk to the counter.", "Pick up the apple.",
                                        "Rinse the apple in the sink.", "Put the apple in the fridge."};
  auto a = fp32.NewSession(goal, ins);
  auto b = int8.NewSession(goal, ins);
  EXPECT_TRUE(a.ok() && b.ok());
  Agreement r;
  if (!a.ok() || !b.ok()) return r;
  std::mt19937 rng(seed);
  Panorama p;
  StepOutput oa, ob;
  for (int t = 0; t < steps; ++t) {
    MakePanorama(c, &rng, &p);
    const absl::Status sa = fp32.Step(*a, p.in, &oa), sb = int8.Step(*b, p.in, &ob);
    EXPECT_TRUE(sa.ok()) << sa;
    EXPECT_TRUE(sb.ok()) << sb;
    if (!sa.ok() || !sb.ok()) break;
    r.action = std::max(r.action, MaxDiff(oa.action_logits, ob.action_logits));
    r.object = std::max(r.object, MaxDiff(oa.object_logits, ob.object_logits));
    r.next = std::max(r.next,
                      std::fabs(static_cast<double>(oa.next_instruction_logit) - ob.next_instruction_logit));
    const auto [lo, hi] = std::minmax_element(oa.action_logits.begin(), oa.action_logits.end());
    r.action_range = std::max(r.action_range, static_cast<double>(*hi - *lo));
    r.same_action += oa.action == ob.action;
    ++r.steps;
    EXPECT_TRUE(int8.SetPrevious(*b, oa.action).ok());
    EXPECT_TRUE(int8.SetInstruction(*b, a->instruction_index()).ok());
  }
  std::printf(
      "[int8] %d steps: max |d logit| action %.4f (fp32 range %.2f) object %.4f next %.4f; "
      "same action %d/%d\n",
      r.steps, r.action, r.action_range, r.object, r.next, r.same_action, r.steps);
  return r;
}

void LoadBoth(const std::string& dir, std::unique_ptr<Model>* fp32, std::unique_ptr<Model>* int8) {
  ASSERT_FALSE(dir.empty()) << "no model folder given";
  auto a = Model::Load(dir);
  ASSERT_TRUE(a.ok()) << a.status();
  auto b = Model::Load(dir, LoadOptions{WeightMode::kInt8});
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ((*a)->weights(), WeightMode::kFp32);
  EXPECT_EQ((*b)->weights(), WeightMode::kInt8);
  EXPECT_EQ((*a)->parameter_count(), (*b)->parameter_count());
  EXPECT_EQ((*a)->weight_dtype(), (*b)->weight_dtype());
  *fp32 = std::move(*a);
  *int8 = std::move(*b);
}

// Bounds from what was measured (docs/model.md, "int8 inference"). Over these 60 steps
// the small models of the recipe's last three stages moved their action logits by at most
// 0.7-1.2% of the fp32 logits' range (0.14-0.27 of 17-23; int8's error grows with the scale
// of what it quantises, so the action bound is relative), their object logits by 0.15-0.21
// and the next-instruction logit by 0.05-0.07, and chose another action on at most 1 step;
// the full-size random model moved over 4 steps by 0.008, 0.05 and 0.002.
TEST(Int8ModelTest, ShippedSmallModelAgreesWithFp32) {
  std::unique_ptr<Model> fp32, int8;
  LoadBoth(Env("EMBERT_SMALL_MODEL_DIR"), &fp32, &int8);
  if (fp32 == nullptr) return;
  const Agreement r = RunBoth(*fp32, *int8, 60, 1);
  EXPECT_EQ(r.steps, 60);
  EXPECT_LE(r.action, 0.025 * r.action_range);
  EXPECT_GE(r.same_action, r.steps - 2);
  EXPECT_LE(r.object, 0.25);
  EXPECT_LE(r.next, 0.1);
  EXPECT_GT(r.action, 0.0) << "int8 gave fp32's logits exactly: is it running int8?";
}

TEST(Int8ModelTest, FullSizeRandomModelAgreesWithFp32) {
  std::unique_ptr<Model> fp32, int8;
  LoadBoth(Env("EMBERT_FULL_MODEL_DIR"), &fp32, &int8);
  if (fp32 == nullptr) return;
  const Agreement r = RunBoth(*fp32, *int8, 4, 2);
  EXPECT_EQ(r.steps, 4);
  EXPECT_LE(r.action, 0.02);
  EXPECT_LE(r.object, 0.1);
  EXPECT_LE(r.next, 0.01);
  EXPECT_GT(r.action, 0.0) << "int8 gave fp32's logits exactly: is it running int8?";
}

bool SameBits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

// The int8 folder python wrote (EMBERT_PARITY_DIR/model-int8) holds the codes and scales C++
// computes when it quantises EMBERT_PARITY_DIR/model at load: the same outputs, bit for bit.
TEST(Int8ModelTest, FolderOfInt8WeightsEqualsQuantisingAtLoad) {
  const std::string dir = Env("EMBERT_PARITY_DIR");
  ASSERT_FALSE(dir.empty()) << "EMBERT_PARITY_DIR is not set";
  auto at_load = Model::Load(dir + "/model", LoadOptions{WeightMode::kInt8});
  ASSERT_TRUE(at_load.ok()) << at_load.status();
  auto shipped = Model::Load(dir + "/model-int8", LoadOptions{WeightMode::kInt8});
  ASSERT_TRUE(shipped.ok()) << shipped.status();
  EXPECT_EQ((*shipped)->weights(), WeightMode::kInt8);
  EXPECT_EQ((*shipped)->weight_dtype(), "F32");
  EXPECT_EQ((*shipped)->parameter_count(), (*at_load)->parameter_count());
  const ModelConfig& c = (*at_load)->config();
  auto a = (*at_load)->NewSession("Put a mug away.", {"Walk to the mug.", "Pick it up."});
  auto b = (*shipped)->NewSession("Put a mug away.", {"Walk to the mug.", "Pick it up."});
  ASSERT_TRUE(a.ok() && b.ok());
  std::mt19937 rng(4);
  Panorama p;
  StepOutput oa, ob;
  for (int t = 0; t < 12; ++t) {
    MakePanorama(c, &rng, &p);
    ASSERT_TRUE((*at_load)->Step(*a, p.in, &oa).ok());
    ASSERT_TRUE((*shipped)->Step(*b, p.in, &ob).ok());
    EXPECT_TRUE(SameBits(oa.action_logits, ob.action_logits)) << "step " << t;
    EXPECT_TRUE(SameBits(oa.object_logits, ob.object_logits)) << "step " << t;
    EXPECT_TRUE(SameBits(oa.state, ob.state)) << "step " << t;
  }
}

// a copy of EMBERT_PARITY_DIR/model-int8 whose weights the test rewrites
class Int8FolderTest : public FolderCopyTest {
 protected:
  void SetUp() override {
    const std::string src = Env("EMBERT_PARITY_DIR") + "/model-int8";
    ASSERT_TRUE(fs::exists(src + "/model.safetensors")) << src;
    CopyFolder(src, "int8_");
  }

  std::string LoadError(WeightMode weights) {
    auto m = Model::Load(dir_, LoadOptions{weights});
    EXPECT_FALSE(m.ok());
    return m.ok() ? "" : std::string(m.status().message());
  }
};

const char kQuery[] = "embert.bert.encoder.layer.0.attention.self.query.weight";
const char kLogits[] = "actor._linear_layers.1.weight";

TEST_F(Int8FolderTest, Fp32RefusesAFolderOfInt8Weights) {
  EXPECT_THAT(LoadError(WeightMode::kFp32), HasSubstr("ships int8 weights, load it with weights = int8"));
}

TEST_F(Int8FolderTest, RefusesAnInt8WeightOnALayerThatRunsFp32) {
  const TensorInfo* t = original_->Find(kLogits);
  ASSERT_NE(t, nullptr);
  Rewrite(kLogits, [&](SafetensorsWriter& w) {
    w.AddRaw(kLogits, DType::kI8, t->shape, std::string(static_cast<size_t>(t->numel()), '\1'));
    w.Add(std::string(kLogits) + "_scale", {t->shape[0]},
          std::vector<float>(static_cast<size_t>(t->shape[0]), 1.0f));
  });
  EXPECT_THAT(LoadError(WeightMode::kInt8),
              HasSubstr(std::string("tensor '") + kLogits + "' is I8, but this layer runs in fp32"));
}

TEST_F(Int8FolderTest, RefusesMissingOrMistypedScales) {
  const std::string scale = std::string(kQuery) + "_scale";
  Rewrite(scale, [](SafetensorsWriter&) {});
  EXPECT_THAT(LoadError(WeightMode::kInt8), HasSubstr("tensor '" + scale + "' is missing"));
  const TensorInfo* t = original_->Find(kQuery);
  ASSERT_NE(t, nullptr);
  Rewrite(scale, [&](SafetensorsWriter& w) {
    w.AddRaw(scale, DType::kI32, {t->shape[0]}, std::string(static_cast<size_t>(t->shape[0]) * 4, '\0'));
  });
  EXPECT_THAT(LoadError(WeightMode::kInt8), HasSubstr("'" + scale + "' has dtype I32, expected F32"));
  Rewrite(scale, [&](SafetensorsWriter& w) {
    w.Add(scale, {t->shape[0] - 1}, std::vector<float>(static_cast<size_t>(t->shape[0] - 1), 1.0f));
  });
  EXPECT_THAT(LoadError(WeightMode::kInt8), HasSubstr("'" + scale + "' has shape"));
}

TEST(Int8ModelTest, WeightModeNames) {
  EXPECT_STREQ(WeightModeName(WeightMode::kFp32), "fp32");
  EXPECT_STREQ(WeightModeName(WeightMode::kInt8), "int8");
  EXPECT_EQ(*ParseWeightMode("int8"), WeightMode::kInt8);
  EXPECT_EQ(*ParseWeightMode("fp32"), WeightMode::kFp32);
  const absl::StatusOr<WeightMode> bad = ParseWeightMode("int4");
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(bad.status().message()), HasSubstr("weights 'int4' is neither fp32 nor int8"));
}

}  // namespace
}  // namespace embert::model
