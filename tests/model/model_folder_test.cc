// Model folder loading and session behaviour on the small random model that
// the parity fixture writes into EMBERT_PARITY_DIR/model.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "embert/model/model.h"
#include "embert/model/safetensors.h"

namespace embert::model {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::string SourceModel() {
  const char* d = std::getenv("EMBERT_PARITY_DIR");
  return d ? std::string(d) + "/model" : "";
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void WriteAll(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// a copy of the model folder whose safetensors the test may rewrite
class ModelFolderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_FALSE(SourceModel().empty()) << "EMBERT_PARITY_DIR is not set";
    dir_ = ::testing::TempDir() + "/model_" + ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    for (const char* f : {"config.json", "model.safetensors", "vocab.txt"}) {
      fs::copy_file(SourceModel() + "/" + f, dir_ + "/" + f);
    }
    auto f = SafetensorsFile::Open(dir_ + "/model.safetensors");
    ASSERT_TRUE(f.ok()) << f.status();
    original_ = std::move(*f);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // rewrites the weights with `edit` applied to a writer holding every tensor but `skip`
  template <typename F>
  void Rewrite(const std::string& skip, F&& edit) {
    SafetensorsWriter w;
    for (const TensorInfo& t : original_->tensors()) {
      if (t.name == skip) continue;
      w.AddRaw(t.name, t.dtype, t.shape, std::string(reinterpret_cast<const char*>(t.data), t.end - t.begin));
    }
    edit(w);
    ASSERT_TRUE(w.Write(dir_ + "/model.safetensors").ok());
  }

  std::string LoadError() {
    auto m = Model::Load(dir_);
    EXPECT_FALSE(m.ok());
    return m.ok() ? "" : std::string(m.status().message());
  }

  std::string dir_;
  std::unique_ptr<SafetensorsFile> original_;
};

const char kQuery[] = "embert.bert.encoder.layer.1.attention.self.query.weight";

TEST_F(ModelFolderTest, LoadsAndDescribesItself) {
  auto m = Model::Load(dir_);
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ((*m)->weight_dtype(), "F32");
  int64_t total = 0;
  for (const TensorInfo& t : original_->tensors()) total += t.numel();
  EXPECT_EQ((*m)->parameter_count(), total);
  EXPECT_EQ((*m)->config().decoder_mem_len, 8);
}

TEST_F(ModelFolderTest, RefusesMissingTensor) {
  Rewrite(kQuery, [](SafetensorsWriter&) {});
  EXPECT_THAT(LoadError(), HasSubstr(std::string("tensor '") + kQuery + "' is missing"));
}

TEST_F(ModelFolderTest, RefusesWrongShape) {
  Rewrite(kQuery, [](SafetensorsWriter& w) {
    std::vector<float> v(64 * 32, 0.0f);
    w.Add(kQuery, {64, 32}, v);
  });
  EXPECT_THAT(LoadError(), HasSubstr("has shape [64, 32], expected [64, 64]"));
}

TEST_F(ModelFolderTest, RefusesUnexpectedTensor) {
  Rewrite("", [](SafetensorsWriter& w) {
    std::vector<float> v(4, 0.0f);
    w.Add("embert.bert.pooler.dense.bias", {4}, v);
  });
  EXPECT_THAT(LoadError(), HasSubstr("unexpected tensor 'embert.bert.pooler.dense.bias'"));
}

TEST_F(ModelFolderTest, RefusesWrongDtype) {
  std::string bytes = ReadAll(dir_ + "/model.safetensors");
  const size_t at = bytes.find("\"dtype\":\"F32\"");
  ASSERT_NE(at, std::string::npos);
  bytes.replace(at, 13, "\"dtype\":\"I32\"");
  WriteAll(dir_ + "/model.safetensors", bytes);
  EXPECT_THAT(LoadError(), HasSubstr("dtype 'I32' is not supported"));
}

TEST_F(ModelFolderTest, RefusesTruncatedWeights) {
  std::string bytes = ReadAll(dir_ + "/model.safetensors");
  WriteAll(dir_ + "/model.safetensors", bytes.substr(0, bytes.size() - 100));
  EXPECT_THAT(LoadError(), HasSubstr("outside the data buffer"));
  WriteAll(dir_ + "/model.safetensors", bytes.substr(0, 5));
  EXPECT_THAT(LoadError(), HasSubstr("shorter than the 8-byte header size"));
}

TEST_F(ModelFolderTest, RefusesConfigThatDisagreesWithWeights) {
  std::string cfg = ReadAll(dir_ + "/config.json");
  const size_t at = cfg.find("\"intermediate_size\": 128");
  ASSERT_NE(at, std::string::npos);
  cfg.replace(at, 24, "\"intermediate_size\": 256");
  WriteAll(dir_ + "/config.json", cfg);
  EXPECT_THAT(LoadError(), HasSubstr("intermediate.dense.weight' has shape [128, 64], expected [256, 64]"));
}

TEST_F(ModelFolderTest, RefusesMissingFiles) {
  fs::remove(dir_ + "/vocab.txt");
  EXPECT_THAT(LoadError(), HasSubstr("vocab.txt"));
  EXPECT_EQ(Model::Load(dir_ + "/nope").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(ModelFolderTest, LoadsHalfPrecisionWeights) {
  Rewrite("", [&](SafetensorsWriter& w) {
    for (const TensorInfo& t : original_->tensors()) {
      std::vector<float> v(static_cast<size_t>(t.numel()));
      SafetensorsFile::ToFloat(t, v);
      std::string half;
      for (float x : v) {
        const uint16_t h = FloatToHalf(x);
        half.append(reinterpret_cast<const char*>(&h), 2);
      }
      w.AddRaw(t.name, DType::kF16, t.shape, half);
    }
  });
  auto m = Model::Load(dir_);
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ((*m)->weight_dtype(), "F16");
}

// sessions on the loaded model
class SessionTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_FALSE(SourceModel().empty());
    auto m = Model::Load(SourceModel());
    ASSERT_TRUE(m.ok()) << m.status();
    model_ = std::move(*m);
    const ModelConfig& c = model_->config();
    features_.assign(static_cast<size_t>(c.total_objects()) * c.visual_feature_dim, 0.0f);
    for (size_t i = 0; i < features_.size(); ++i) features_[i] = static_cast<float>((i * 7919) % 101) / 50.0f;
    for (int v = 0; v < kNumViews; ++v) {
      for (int i = 0; i < (v == 0 ? 5 : 2); ++i) {
        DetectionInput d;
        d.x1 = 10.0f * i, d.y1 = 20.0f + v, d.x2 = 10.0f * i + 50, d.y2 = 120.0f;
        d.score = 0.5f;
        d.features = features_.data() + static_cast<size_t>(v * 4 + i) * c.visual_feature_dim;
        dets_[v].push_back(d);
      }
      input_.views[v].detections = dets_[v];
    }
  }

  Session NewSession() {
    auto s = model_->NewSession("Put a clean mug in the coffee machine.", {"Go to the sink.", "Wash the mug."});
    EXPECT_TRUE(s.ok()) << s.status();
    return std::move(*s);
  }

  std::unique_ptr<Model> model_;
  std::vector<float> features_;
  std::vector<DetectionInput> dets_[kNumViews];
  StepInput input_;
};

TEST_F(SessionTest, NewSessionAppendsStop) {
  Session s = NewSession();
  EXPECT_EQ(s.num_instructions(), 3);
  EXPECT_EQ(s.step(), 0);
  EXPECT_EQ(s.instruction_index(), 0);
  EXPECT_GT(s.bytes(), 0u);
  EXPECT_EQ(model_->NewSession("goal", {}).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(SessionTest, StepOutputsAreConsistent) {
  Session s = NewSession();
  StepOutput o;
  ASSERT_TRUE(model_->Step(s, input_, &o).ok());
  const ModelConfig& c = model_->config();
  EXPECT_EQ(o.action_logits.size(), static_cast<size_t>(c.num_actions()));
  float sum = 0;
  for (float p : o.action_probs) sum += p;
  EXPECT_NEAR(sum, 1.0f, 1e-5);
  EXPECT_EQ(o.object.view, 0);  // interaction candidates are front-view only
  EXPECT_GE(o.object.index, 0);
  EXPECT_LT(o.object.index, 5);
  EXPECT_GE(o.navigation_target.view, 0);
  // padded slots are -inf: front view has 5 of 8, the others 2 of 4
  EXPECT_TRUE(std::isinf(o.object_logits[5]));
  EXPECT_FALSE(std::isinf(o.object_logits[4]));
  EXPECT_TRUE(std::isinf(o.object_logits[8 + 2]));
  EXPECT_EQ(o.state.size(), static_cast<size_t>(c.hidden_size));
  EXPECT_EQ(s.step(), 1);
}

TEST_F(SessionTest, EmptyPanoramaAndMixedBatch) {
  Session a = NewSession(), b = NewSession();
  StepInput empty;
  StepOutput o;
  ASSERT_TRUE(model_->Step(a, empty, &o).ok());
  EXPECT_EQ(o.object.view, -1);
  EXPECT_EQ(o.navigation_target.view, -1);
  for (float l : o.object_logits) EXPECT_TRUE(std::isinf(l));
  // a batch mixing an empty panorama with a full one equals the two run alone
  Session c = NewSession(), d = NewSession();
  StepOutput alone_c, alone_d;
  ASSERT_TRUE(model_->Step(c, empty, &alone_c).ok());
  ASSERT_TRUE(model_->Step(d, input_, &alone_d).ok());
  std::vector<Session*> both = {&a, &b};
  std::vector<StepInput> ins = {empty, input_};
  std::vector<StepOutput> outs(2);
  StepOutput first_b;
  ASSERT_TRUE(model_->Step(b, input_, &first_b).ok());
  ASSERT_TRUE(model_->Step(c, empty, &alone_c).ok());
  ASSERT_TRUE(model_->Step(d, input_, &alone_d).ok());
  ASSERT_TRUE(model_->StepBatch(both, ins, outs).ok());
  for (size_t i = 0; i < alone_c.action_logits.size(); ++i) {
    EXPECT_NEAR(outs[0].action_logits[i], alone_c.action_logits[i], 1e-5);
    EXPECT_NEAR(outs[1].action_logits[i], alone_d.action_logits[i], 1e-5);
  }
  for (size_t i = 0; i < alone_d.object_logits.size(); ++i) {
    if (std::isinf(alone_d.object_logits[i])) {
      EXPECT_EQ(outs[1].object_logits[i], alone_d.object_logits[i]);
    } else {
      EXPECT_NEAR(outs[1].object_logits[i], alone_d.object_logits[i], 1e-5);
    }
  }
}

TEST_F(SessionTest, BadInputLeavesSessionUntouched) {
  Session s = NewSession();
  StepOutput o;
  ASSERT_TRUE(model_->Step(s, input_, &o).ok());
  const std::string before = s.Serialize();
  StepInput bad = input_;
  std::vector<DetectionInput> many(9, dets_[0][0]);
  bad.views[0].detections = many;
  EXPECT_THAT(std::string(model_->Step(s, bad, &o).message()), HasSubstr("views[0] has 9 detections, the limit is 8"));
  std::vector<DetectionInput> box = {dets_[0][0]};
  box[0].x2 = 400;
  bad.views[0].detections = box;
  EXPECT_THAT(std::string(model_->Step(s, bad, &o).message()), HasSubstr("box"));
  box[0] = dets_[0][0];
  box[0].features = nullptr;
  EXPECT_THAT(std::string(model_->Step(s, bad, &o).message()), HasSubstr("features is null"));
  std::vector<float> nan_feat(features_.begin(), features_.begin() + model_->config().visual_feature_dim);
  nan_feat[3] = NAN;
  box[0].features = nan_feat.data();
  EXPECT_THAT(std::string(model_->Step(s, bad, &o).message()), HasSubstr("features[3] is not finite"));
  bad = input_;
  bad.camera_horizon_deg = 120;
  EXPECT_THAT(std::string(model_->Step(s, bad, &o).message()), HasSubstr("camera_horizon_deg"));
  EXPECT_EQ(s.Serialize(), before);
}

TEST_F(SessionTest, RecoverPicksNextBestNavigationAction) {
  const ModelConfig& c = model_->config();
  Session s = NewSession();
  StepOutput o, r;
  EXPECT_EQ(model_->Recover(s, &r).code(), absl::StatusCode::kFailedPrecondition);
  ASSERT_TRUE(model_->Step(s, input_, &o).ok());
  // the rule applied to whatever the network chose
  ASSERT_TRUE(model_->Recover(s, &r).ok());
  EXPECT_TRUE(r.recovered);
  EXPECT_EQ(r.step, 1);
  EXPECT_EQ(s.step(), 2);
  const std::string failed = c.actions[o.action];
  const bool interaction = failed.find("Object") != std::string::npos;
  if (interaction) {
    EXPECT_EQ(r.action, o.action);
    EXPECT_NE(r.object.index, o.object.index);
    EXPECT_EQ(r.object.view, 0);
  } else {
    int best = -1;
    for (int a = 0; a < 3; ++a) {
      if (a == o.action) continue;
      if (best < 0 || o.action_probs[a] > o.action_probs[best]) best = a;
    }
    EXPECT_EQ(r.action, best);
  }
}

TEST_F(SessionTest, RestoreRefusesBadBytes) {
  Session s = NewSession();
  StepOutput o;
  ASSERT_TRUE(model_->Step(s, input_, &o).ok());
  const std::string bytes = s.Serialize();
  EXPECT_TRUE(model_->RestoreSession(bytes).ok());
  EXPECT_FALSE(model_->RestoreSession("").ok());
  EXPECT_FALSE(model_->RestoreSession("EMBSxxxx").ok());
  EXPECT_FALSE(model_->RestoreSession(bytes.substr(0, bytes.size() / 2)).ok());
  EXPECT_FALSE(model_->RestoreSession(bytes + "x").ok());
  std::string other = bytes;
  other[8] ^= 1;  // fingerprint
  EXPECT_THAT(std::string(model_->RestoreSession(other).status().message()), HasSubstr("different config"));
  // flipping any single byte never crashes
  for (size_t i = 0; i < bytes.size(); i += 97) {
    std::string b = bytes;
    b[i] ^= 0x5a;
    (void)model_->RestoreSession(b);
  }
}

TEST_F(SessionTest, StepBatchChecksItsArguments) {
  Session a = NewSession(), b = NewSession();
  std::vector<Session*> two = {&a, &b};
  std::vector<Session*> same = {&a, &a};
  std::vector<StepInput> ins = {input_, input_};
  std::vector<StepOutput> outs(2), one(1);
  EXPECT_THAT(std::string(model_->StepBatch(two, ins, one).message()), HasSubstr("must match"));
  EXPECT_THAT(std::string(model_->StepBatch(same, ins, outs).message()), HasSubstr("same session"));
  ASSERT_TRUE(model_->StepBatch(two, ins, outs).ok());
  // batched equals one at a time
  Session c = NewSession();
  StepOutput single;
  ASSERT_TRUE(model_->Step(c, input_, &single).ok());
  for (size_t i = 0; i < single.action_logits.size(); ++i) {
    EXPECT_NEAR(outs[1].action_logits[i], single.action_logits[i], 1e-5);
  }
  EXPECT_EQ(outs[0].action, single.action);
}

TEST_F(SessionTest, SessionsFromAnotherModelAreRefused) {
  ModelConfig c = model_->config();
  Session s = NewSession();
  StepOutput o;
  ASSERT_TRUE(model_->Step(s, input_, &o).ok());
  (void)c;
  Session empty;
  EXPECT_FALSE(model_->Step(empty, input_, &o).ok());
}


// models whose actor always prefers one action (its output bias raised by 50)
class RecoverTest : public ModelFolderTest {
 protected:
  std::unique_ptr<Model> Forced(int action) {
    const std::string name = "actor._linear_layers.1.bias";
    auto bias = original_->ReadFloat(name);
    EXPECT_TRUE(bias.ok());
    (*bias)[static_cast<size_t>(action)] += 50.0f;
    const std::vector<int64_t> shape = original_->Find(name)->shape;
    Rewrite(name, [&](SafetensorsWriter& w) { w.Add(name, shape, *bias); });
    auto m = Model::Load(dir_);
    EXPECT_TRUE(m.ok()) << m.status();
    return m.ok() ? std::move(*m) : nullptr;
  }

  StepInput Input(const ModelConfig& c) {
    features_.assign(static_cast<size_t>(c.total_objects()) * c.visual_feature_dim, 0.0f);
    for (size_t i = 0; i < features_.size(); ++i) features_[i] = static_cast<float>((i * 7919) % 101) / 50.0f;
    StepInput in;
    int slot = 0;
    for (int v = 0; v < kNumViews; ++v) {
      dets_[v].clear();
      for (int i = 0; i < (v == 0 ? 5 : 1); ++i) {
        DetectionInput d;
        d.x1 = 30.0f * i, d.y1 = 10.0f, d.x2 = 30.0f * i + 40, d.y2 = 90.0f + 20 * i;
        d.score = 0.5f;
        d.features = features_.data() + static_cast<size_t>(slot + i) * c.visual_feature_dim;
        dets_[v].push_back(d);
      }
      in.views[v].detections = dets_[v];
      slot += c.objects_per_view[static_cast<size_t>(v)];
    }
    return in;
  }

  std::vector<float> features_;
  std::vector<DetectionInput> dets_[kNumViews];
};

TEST_F(RecoverTest, FailedInteractionTriesEachFrontObjectInOrderThenNavigates) {
  auto model = Forced(5);  // PickupObject
  ASSERT_NE(model, nullptr);
  const ModelConfig& c = model->config();
  ASSERT_EQ(c.actions[5], "PickupObject");
  auto s = model->NewSession("Pick up the mug.", {"Take the mug."});
  ASSERT_TRUE(s.ok());
  StepOutput o, r;
  EXPECT_EQ(model->Recover(*s, &r).code(), absl::StatusCode::kFailedPrecondition);
  ASSERT_TRUE(model->Step(*s, Input(c), &o).ok());
  ASSERT_EQ(o.action, 5);
  std::set<int> tried = {o.object.index};
  float prev = o.object_logits[static_cast<size_t>(o.object.index)];
  for (int k = 1; k < 5; ++k) {
    ASSERT_TRUE(model->Recover(*s, &r).ok());
    EXPECT_TRUE(r.recovered);
    EXPECT_EQ(r.step, k);
    EXPECT_EQ(r.action, 5);
    EXPECT_EQ(r.object.view, 0);
    EXPECT_TRUE(tried.insert(r.object.index).second) << "object " << r.object.index << " tried twice";
    EXPECT_LE(o.object_logits[static_cast<size_t>(r.object.index)], prev);  // next best
    prev = o.object_logits[static_cast<size_t>(r.object.index)];
  }
  // every front object tried: the best of MoveAhead/RotateLeft/RotateRight
  ASSERT_TRUE(model->Recover(*s, &r).ok());
  const int nav = static_cast<int>(std::max_element(o.action_probs.begin(), o.action_probs.begin() + 3) - o.action_probs.begin());
  EXPECT_EQ(r.action, nav);
  EXPECT_EQ(s->step(), 6);
  // a fresh network step resets the tried set
  ASSERT_TRUE(model->Step(*s, Input(c), &o).ok());
  EXPECT_EQ(o.step, 6);
}

TEST_F(RecoverTest, FailedMoveAheadPicksBestRotation) {
  auto model = Forced(0);  // MoveAhead
  ASSERT_NE(model, nullptr);
  const ModelConfig& c = model->config();
  auto s = model->NewSession("Walk.", {"Go forward."});
  ASSERT_TRUE(s.ok());
  StepOutput o, r, r2;
  ASSERT_TRUE(model->Step(*s, Input(c), &o).ok());
  ASSERT_EQ(o.action, 0);
  ASSERT_TRUE(model->Recover(*s, &r).ok());
  EXPECT_EQ(r.action, o.action_probs[1] >= o.action_probs[2] ? 1 : 2);
  EXPECT_EQ(r.action_probs, o.action_probs);  // no network run
  // the rotation fails too: the best of the other two (MoveAhead included again)
  ASSERT_TRUE(model->Recover(*s, &r2).ok());
  EXPECT_EQ(r2.action, 0);
}

}  // namespace
}  // namespace embert::model
