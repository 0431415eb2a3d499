// The model under each available GEMM kernel (embert/model/gemm_kernel.h), on the small
// random model the parity fixture writes into EMBERT_PARITY_DIR/model: the steps' outputs
// agree across kernels, and Model::Load refuses an EMBERT_GEMM_KERNEL it cannot honour.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "embert/model/gemm_kernel.h"
#include "embert/model/model.h"

namespace embert::model {
namespace {

using ::testing::HasSubstr;

std::string ModelDir() {
  const char* d = std::getenv("EMBERT_PARITY_DIR");
  return d ? std::string(d) + "/model" : "";
}

// Five steps of one session; every output that carries a value, in one vector.
std::vector<float> RunEpisode(const Model& model) {
  const ModelConfig& c = model.config();
  std::vector<float> features(static_cast<size_t>(c.total_objects()) * c.visual_feature_dim);
  for (size_t i = 0; i < features.size(); ++i)
    features[i] = static_cast<float>((i * 7919) % 101) / 50.0f - 1.0f;
  std::vector<DetectionInput> dets[kNumViews];
  StepInput in;
  for (int v = 0, slot = 0; v < kNumViews; ++v) {
    for (int i = 0; i < c.objects_per_view[v]; ++i, ++slot) {
      DetectionInput d;
      d.x1 = 12.0f * i, d.y1 = 20.0f + v, d.x2 = 12.0f * i + 50, d.y2 = 120.0f;
      d.score = 0.8f;
      d.features = features.data() + static_cast<size_t>(slot) * c.visual_feature_dim;
      dets[v].push_back(d);
    }
    in.views[v].detections = dets[v];
  }
  auto s = model.NewSession("Put a clean mug in the coffee machine.", {"Go to the sink.", "Wash the mug."});
  EXPECT_TRUE(s.ok()) << s.status();
  std::vector<float> all;
  for (int step = 0; step < 5 && s.ok(); ++step) {
    StepOutput o;
    const absl::Status st = model.Step(*s, in, &o);
    EXPECT_TRUE(st.ok()) << st;
    if (!st.ok()) break;
    all.insert(all.end(), o.action_logits.begin(), o.action_logits.end());
    for (float l : o.object_logits) all.push_back(std::isinf(l) ? 0.0f : l);
    all.push_back(o.next_instruction_logit);
    all.insert(all.end(), o.state.begin(), o.state.end());
    in.agent_yaw_deg += 90;
  }
  return all;
}

class GemmKernelModelTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_FALSE(ModelDir().empty()) << "EMBERT_PARITY_DIR is not set";
    saved_ = ActiveGemmKernel();
  }
  void TearDown() override {
    unsetenv("EMBERT_GEMM_KERNEL");
    EXPECT_TRUE(SetGemmKernel(saved_).ok());
  }
  GemmKernel saved_ = GemmKernel::kGeneric;
};

// The kernels differ only in float rounding (fused or unfused multiply-adds in the linear
// layers, Eigen's summation order in attention, the row kernels' vector width): through the
// small model's layers that stays within 1e-4 of each output's magnitude (at least 1), the
// parity test's tolerance against PyTorch (measured: 2e-6).
TEST_F(GemmKernelModelTest, StepOutputsAgreeAcrossKernels) {
  auto m = Model::Load(ModelDir());
  ASSERT_TRUE(m.ok()) << m.status();
  const std::vector<GemmKernel> kernels = AvailableGemmKernels();
  std::vector<std::vector<float>> outs;
  for (GemmKernel k : kernels) {
    ASSERT_TRUE(SetGemmKernel(k).ok());
    outs.push_back(RunEpisode(**m));
  }
  for (size_t k = 1; k < kernels.size(); ++k) {
    ASSERT_EQ(outs[k].size(), outs[0].size());
    double worst = 0;
    for (size_t i = 0; i < outs[0].size(); ++i) {
      const double d = std::fabs(static_cast<double>(outs[k][i]) - outs[0][i]);
      worst = std::max(worst, d / std::max(1.0, std::fabs(static_cast<double>(outs[0][i]))));
    }
    EXPECT_LE(worst, 1e-4) << GemmKernelName(kernels[k]) << " against " << GemmKernelName(kernels[0]);
    RecordProperty(std::string("worst_") + GemmKernelName(kernels[k]), std::to_string(worst));
  }
  std::vector<std::string> lacking;
  for (GemmKernel k : {GemmKernel::kAvx512, GemmKernel::kAvx2}) {
    if (!GemmKernelAvailable(k)) lacking.emplace_back(GemmKernelName(k));
  }
  if (!lacking.empty()) {
    GTEST_SKIP() << "this CPU lacks the " << ::testing::PrintToString(lacking)
                 << " kernel(s): not compared; the available ones agreed";
  }
}

TEST_F(GemmKernelModelTest, LoadRefusesAKernelItCannotRun) {
  setenv("EMBERT_GEMM_KERNEL", "avx1024", 1);
  auto bad = Model::Load(ModelDir());
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(bad.status().message()), HasSubstr("EMBERT_GEMM_KERNEL"));
  EXPECT_THAT(std::string(bad.status().message()), HasSubstr("avx1024"));
  for (GemmKernel k : {GemmKernel::kAvx512, GemmKernel::kAvx2}) {
    if (GemmKernelAvailable(k)) continue;
    setenv("EMBERT_GEMM_KERNEL", GemmKernelName(k), 1);
    auto lacking = Model::Load(ModelDir());
    ASSERT_FALSE(lacking.ok());
    EXPECT_EQ(lacking.status().code(), absl::StatusCode::kFailedPrecondition);
  }
  setenv("EMBERT_GEMM_KERNEL", "generic", 1);
  auto ok = Model::Load(ModelDir());
  EXPECT_TRUE(ok.ok()) << ok.status();
}

}  // namespace
}  // namespace embert::model
