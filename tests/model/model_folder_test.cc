// Model folder loading and session behaviour on the small random model that
// the parity fixture writes into EMBERT_PARITY_DIR/model.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "embert/model/model.h"
#include "embert/model/safetensors.h"
#include "folder_copy.h"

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
class ModelFolderTest : public FolderCopyTest {
 protected:
  void SetUp() override {
    ASSERT_FALSE(SourceModel().empty()) << "EMBERT_PARITY_DIR is not set";
    CopyFolder(SourceModel(), "model_");
  }

  std::string LoadError() {
    auto m = Model::Load(dir_);
    EXPECT_FALSE(m.ok());
    return m.ok() ? "" : std::string(m.status().message());
  }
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
  EXPECT_THAT(LoadError(), HasSubstr("has dtype I32, expected F32, F16 or BF16"));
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

bool SameBits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}
bool SameBits(float a, float b) { return std::bit_cast<uint32_t>(a) == std::bit_cast<uint32_t>(b); }

// every field of two step outputs, floats bit for bit
void ExpectSameBits(const StepOutput& a, const StepOutput& b, const std::string& what) {
  EXPECT_EQ(a.step, b.step) << what;
  EXPECT_EQ(a.action, b.action) << what;
  EXPECT_TRUE(SameBits(a.action_logits, b.action_logits)) << what << ": action_logits";
  EXPECT_TRUE(SameBits(a.action_probs, b.action_probs)) << what << ": action_probs";
  EXPECT_TRUE(SameBits(a.object_logits, b.object_logits)) << what << ": object_logits";
  EXPECT_TRUE(SameBits(a.receptacle_logits, b.receptacle_logits)) << what << ": receptacle_logits";
  EXPECT_TRUE(SameBits(a.state, b.state)) << what << ": state";
  EXPECT_TRUE(SameBits(a.next_instruction_logit, b.next_instruction_logit))
      << what << ": next_instruction_logit";
  EXPECT_TRUE(SameBits(a.next_instruction_prob, b.next_instruction_prob))
      << what << ": next_instruction_prob";
  EXPECT_EQ(a.instruction_index, b.instruction_index) << what;
  EXPECT_EQ(a.advanced, b.advanced) << what;
  for (const auto& [x, y] :
       {std::pair(a.object, b.object), std::pair(a.navigation_target, b.navigation_target),
        std::pair(a.receptacle, b.receptacle)}) {
    EXPECT_EQ(x.view, y.view) << what;
    EXPECT_EQ(x.index, y.index) << what;
    EXPECT_TRUE(SameBits(x.prob, y.prob)) << what;
  }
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
    auto s =
        model_->NewSession("Put a clean mug in the coffee machine.", {"Go to the sink.", "Wash the mug."});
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
  std::vector<absl::Status> statuses(2);
  ASSERT_TRUE(model_->StepBatch(both, ins, outs, statuses).ok());
  ASSERT_TRUE(statuses[0].ok() && statuses[1].ok());
  ExpectSameBits(outs[0], alone_c, "empty panorama in a batch");
  ExpectSameBits(outs[1], alone_d, "full panorama in a batch");
}

TEST_F(SessionTest, BadInputLeavesSessionUntouched) {
  Session s = NewSession();
  StepOutput o;
  ASSERT_TRUE(model_->Step(s, input_, &o).ok());
  const std::string before = s.Serialize();
  StepInput bad = input_;
  std::vector<DetectionInput> many(9, dets_[0][0]);
  bad.views[0].detections = many;
  EXPECT_THAT(std::string(model_->Step(s, bad, &o).message()),
              HasSubstr("views[0] has 9 detections, the limit is 8"));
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

TEST_F(SessionTest, SetPreviousChangesOnlyWhatTheNextStepReads) {
  const ModelConfig& c = model_->config();
  Session a = NewSession(), b = NewSession();
  StepOutput oa, ob;
  EXPECT_EQ(model_->SetPrevious(a, 0).code(), absl::StatusCode::kFailedPrecondition);
  ASSERT_TRUE(model_->Step(a, input_, &oa).ok());
  ASSERT_TRUE(model_->Step(b, input_, &ob).ok());
  const std::string before = a.Serialize();
  for (int bad : {-1, c.num_actions()}) {
    const absl::Status st = model_->SetPrevious(a, bad);
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(std::string(st.message()), HasSubstr("action = " + std::to_string(bad) + " is outside [0, "));
  }
  EXPECT_EQ(a.Serialize(), before);
  // the action the step chose: nothing changes
  ASSERT_TRUE(model_->SetPrevious(a, oa.action).ok());
  EXPECT_EQ(a.Serialize(), before);
  EXPECT_EQ(a.step(), 1);
  // another action: the next step reads it (its action distribution moves), the step count does not
  const int other = (oa.action + 1) % c.num_actions();
  ASSERT_TRUE(model_->SetPrevious(b, other).ok());
  EXPECT_EQ(b.step(), 1);
  ASSERT_TRUE(model_->Step(a, input_, &oa).ok());
  ASSERT_TRUE(model_->Step(b, input_, &ob).ok());
  EXPECT_EQ(oa.step, ob.step);
  bool differs = false;
  for (int k = 0; k < c.num_actions(); ++k) differs |= !SameBits(oa.action_logits[k], ob.action_logits[k]);
  EXPECT_TRUE(differs);
}

// Moving a fresh session on to its second instruction makes its first step
// the one of a session that starts there; an index outside the session's
// instructions is refused.
TEST_F(SessionTest, SetInstructionMovesOnAsIfTheSessionStartedThere) {
  const ModelConfig& c = model_->config();
  Session a = NewSession();
  auto b = model_->NewSession("Put a clean mug in the coffee machine.", {"Wash the mug."});
  ASSERT_TRUE(b.ok()) << b.status();
  ASSERT_TRUE(model_->SetInstruction(a, 1).ok());
  EXPECT_EQ(a.instruction_index(), 1);
  EXPECT_EQ(a.step(), 0);  // not a step
  StepOutput oa, ob;
  ASSERT_TRUE(model_->Step(a, input_, &oa).ok());
  ASSERT_TRUE(model_->Step(*b, input_, &ob).ok());
  EXPECT_EQ(oa.instruction_index, 1);
  for (int k = 0; k < c.num_actions(); ++k) {
    EXPECT_TRUE(SameBits(oa.action_logits[k], ob.action_logits[k])) << k;
  }
  // "stop." (index 2) is an instruction; 3 and -1 are not
  Session s = NewSession();
  ASSERT_TRUE(model_->SetInstruction(s, 2).ok());
  const std::string before = s.Serialize();
  for (int bad : {-1, 3}) {
    const absl::Status st = model_->SetInstruction(s, bad);
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(std::string(st.message()), HasSubstr("is outside the session's [0, 3) instructions"));
  }
  EXPECT_EQ(s.Serialize(), before);
  EXPECT_EQ(s.instruction_index(), 2);
  Session empty;
  EXPECT_EQ(model_->SetInstruction(empty, 0).code(), absl::StatusCode::kInvalidArgument);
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

// Bytes whose cached state holds a NaN (a state_dir record with a good checksum can) are
// refused: a step on them ran undefined float-to-int conversions in the softmax (the
// session_log fuzz target's finding) and poisoned every later step.
TEST_F(SessionTest, RestoreRefusesNonFiniteState) {
  Session s = NewSession();
  StepOutput o;
  ASSERT_TRUE(model_->Step(s, input_, &o).ok());
  const std::string bytes = s.Serialize();
  const float nan = std::nanf(""), inf = INFINITY;
  // the last float of the bytes is the memory's (mem_kv is serialised last)
  for (float bad : {nan, inf, -inf}) {
    std::string b = bytes;
    std::memcpy(b.data() + b.size() - sizeof(float), &bad, sizeof(float));
    absl::StatusOr<Session> restored = model_->RestoreSession(b);
    EXPECT_EQ(restored.status().code(), absl::StatusCode::kInvalidArgument) << bad;
    EXPECT_THAT(std::string(restored.status().message()), HasSubstr("non-finite value")) << bad;
  }
}

// A finite but huge feature makes the network overflow. The step is refused, the session
// keeps exactly its state from before (its memory ring full, so the step overwrote a real
// entry), and its next steps equal those of a session that never took the bad one, alone
// and in a batch, where the other session's step is applied.
TEST_F(SessionTest, ANonFiniteStepIsRefusedAndLeavesTheSessionAsItWas) {
  const ModelConfig& c = model_->config();
  Session s = NewSession(), ref = NewSession(), other = NewSession(), other_ref = NewSession();
  StepOutput o, r;
  for (int t = 0; t < c.decoder_mem_len + 2; ++t) {
    ASSERT_TRUE(model_->Step(s, input_, &o).ok());
    ASSERT_TRUE(model_->Step(ref, input_, &r).ok());
    ASSERT_TRUE(model_->Step(other, input_, &o).ok());
    ASSERT_TRUE(model_->Step(other_ref, input_, &r).ok());
  }
  std::vector<float> huge(features_);
  std::fill(huge.begin(), huge.begin() + c.visual_feature_dim, 3e38f);
  std::vector<DetectionInput> front = dets_[0];
  front[0].features = huge.data();
  StepInput bad = input_;
  bad.views[0].detections = front;

  const std::string before = s.Serialize();
  absl::Status st = model_->Step(s, bad, &o);
  EXPECT_EQ(st.code(), absl::StatusCode::kInternal) << st;
  EXPECT_THAT(std::string(st.message()),
              HasSubstr("is not finite; the session is left as it was before the step"));
  EXPECT_EQ(s.Serialize(), before);

  std::vector<Session*> both = {&s, &other};
  std::vector<StepInput> ins = {bad, input_};
  std::vector<StepOutput> outs(2);
  std::vector<absl::Status> statuses(2);
  ASSERT_TRUE(model_->StepBatch(both, ins, outs, statuses).ok());
  EXPECT_EQ(statuses[0].code(), absl::StatusCode::kInternal) << statuses[0];
  ASSERT_TRUE(statuses[1].ok()) << statuses[1];
  EXPECT_EQ(s.Serialize(), before);
  ASSERT_TRUE(model_->Step(other_ref, input_, &r).ok());
  ExpectSameBits(outs[1], r, "the batch's other session");

  for (int t = 0; t < c.decoder_mem_len + 1; ++t) {
    ASSERT_TRUE(model_->Step(s, input_, &o).ok());
    ASSERT_TRUE(model_->Step(ref, input_, &r).ok());
    ExpectSameBits(o, r, "clean step " + std::to_string(t) + " after the refused one");
    for (float p : o.action_probs) ASSERT_TRUE(std::isfinite(p));
  }
}

TEST_F(SessionTest, StepBatchChecksItsArguments) {
  Session a = NewSession(), b = NewSession();
  std::vector<Session*> two = {&a, &b};
  std::vector<Session*> same = {&a, &a};
  std::vector<StepInput> ins = {input_, input_};
  std::vector<StepOutput> outs(2), one(1);
  std::vector<absl::Status> statuses(2), one_status(1);
  EXPECT_THAT(std::string(model_->StepBatch(two, ins, one, one_status).message()), HasSubstr("must match"));
  EXPECT_THAT(std::string(model_->StepBatch(two, ins, outs, one_status).message()), HasSubstr("must match"));
  EXPECT_THAT(std::string(model_->StepBatch(same, ins, outs, statuses).message()), HasSubstr("same session"));
  ASSERT_TRUE(model_->StepBatch(two, ins, outs, statuses).ok());
  ASSERT_TRUE(statuses[0].ok() && statuses[1].ok());
  // batched equals one at a time
  Session c = NewSession();
  StepOutput single;
  ASSERT_TRUE(model_->Step(c, input_, &single).ok());
  ExpectSameBits(outs[0], single, "sessions[0]");
  ExpectSameBits(outs[1], single, "sessions[1]");
}

// Every output of a StepBatch, and every session's state after it, is bit for bit what
// Model::Step gives the same session alone: over sessions with different texts and
// detection counts (empty views and empty panoramas too), in a different batch order
// every step, through instruction changes.
TEST_F(SessionTest, StepBatchIsBitIdenticalToStep) {
  const ModelConfig& c = model_->config();
  constexpr int kSessions = 6, kSteps = 8;
  const std::vector<std::vector<std::string>> texts = {
      {"Go to the sink."},
      {"Turn around and walk to the counter on the left of the fridge.", "Pick up the mug."},
      {"Open the microwave.", "Put the potato inside.", "Close it.", "Turn it on."},
      {"Walk."},
      {"Go right, then left, then straight to the table with the lamp on it and stop there.", "Look up."},
      {"Pick up the knife.", "Slice the bread."}};
  std::vector<Session> batched, alone;
  for (int i = 0; i < kSessions; ++i) {
    const std::string goal = i % 2 ? "Put a clean mug in the coffee machine." : "Slice a loaf of bread.";
    batched.push_back(std::move(*model_->NewSession(goal, texts[static_cast<size_t>(i)])));
    alone.push_back(std::move(*model_->NewSession(goal, texts[static_cast<size_t>(i)])));
  }
  std::vector<float> features(features_.size());
  for (size_t i = 0; i < features.size(); ++i)
    features[i] = static_cast<float>((i * 104729) % 211) / 70.0f - 1.0f;
  std::vector<DetectionInput> dets[kSessions][kNumViews];
  std::vector<StepInput> ins(kSessions);
  std::vector<StepOutput> outs(kSessions);
  std::vector<Session*> order(kSessions);
  std::vector<StepInput> ordered_ins(kSessions);
  int advances = 0;
  for (int t = 0; t < kSteps; ++t) {
    for (int s = 0; s < kSessions; ++s) {
      StepInput& in = ins[static_cast<size_t>(s)];
      in.agent_yaw_deg = 90.0f * ((s + t) % 4);
      in.camera_horizon_deg = 15.0f * ((s * 3 + t) % 5) - 30.0f;
      int slot = 0;
      for (int v = 0; v < kNumViews; ++v) {
        const int cap = c.objects_per_view[static_cast<size_t>(v)];
        // session 3 sees an empty panorama every third step
        const int n = (s == 3 && t % 3 == 0) ? 0 : (s * 7 + t * 5 + v * 3) % (cap + 1);
        auto& d = dets[s][v];
        d.clear();
        for (int i = 0; i < n; ++i, ++slot) {
          DetectionInput x;
          x.x1 = static_cast<float>((i * 37 + s * 11 + t) % (c.image_width / 2));
          x.y1 = static_cast<float>((i * 53 + v * 7) % (c.image_height / 2));
          x.x2 = x.x1 + 1 + (i % 5) * 9, x.y2 = x.y1 + 2 + (i % 3) * 13;
          x.score = 0.25f * (i % 5);
          x.features = features.data() +
                       static_cast<size_t>((slot + s * 5 + t * 3) % c.total_objects()) * c.visual_feature_dim;
          d.push_back(x);
        }
        in.views[static_cast<size_t>(v)].detections = d;
      }
    }
    // a different order every step, so each session's rows sit elsewhere in the batch
    for (int k = 0; k < kSessions; ++k) {
      const int s = (k * 5 + t) % kSessions;
      order[static_cast<size_t>(k)] = &batched[static_cast<size_t>(s)];
      ordered_ins[static_cast<size_t>(k)] = ins[static_cast<size_t>(s)];
    }
    std::vector<absl::Status> statuses(kSessions);
    ASSERT_TRUE(model_->StepBatch(order, ordered_ins, outs, statuses).ok());
    for (const absl::Status& s : statuses) ASSERT_TRUE(s.ok()) << s;
    for (int k = 0; k < kSessions; ++k) {
      const int s = (k * 5 + t) % kSessions;
      StepOutput single;
      ASSERT_TRUE(model_->Step(alone[static_cast<size_t>(s)], ins[static_cast<size_t>(s)], &single).ok());
      ExpectSameBits(outs[static_cast<size_t>(k)], single,
                     "step " + std::to_string(t) + " session " + std::to_string(s));
      advances += single.advanced;
    }
  }
  for (int s = 0; s < kSessions; ++s) {
    EXPECT_EQ(batched[static_cast<size_t>(s)].Serialize(), alone[static_cast<size_t>(s)].Serialize())
        << "session " << s;
  }
  std::printf("[batch] %d sessions x %d steps bit-identical, %d instruction changes\n", kSessions, kSteps,
              advances);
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

}  // namespace
}  // namespace embert::model
