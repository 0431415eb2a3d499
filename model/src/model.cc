// Model::Load, sessions and the step logic (DESIGN §3).
#include "embert/model/model.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <set>
#include <utility>

#include "absl/strings/str_cat.h"
#include "embert/model/gemm_kernel.h"
#include "model_impl.h"

namespace embert::model {
namespace {

absl::Status ValidateInput(const ModelConfig& c, const StepInput& in, int which) {
  // message prefixes are built only on error: the step path must not allocate
  auto where = [which] { return which >= 0 ? absl::StrCat("inputs[", which, "].") : std::string(); };
  if (!std::isfinite(in.agent_yaw_deg) || std::fabs(in.agent_yaw_deg) > 1e6f) {
    return absl::InvalidArgumentError(absl::StrCat(where(), "agent_yaw_deg must be finite and |.| <= 1e6"));
  }
  if (!std::isfinite(in.camera_horizon_deg) || std::fabs(in.camera_horizon_deg) > 90.0f) {
    return absl::InvalidArgumentError(
        absl::StrCat(where(), "camera_horizon_deg is ", in.camera_horizon_deg, ", must be in [-90, 90]"));
  }
  const float width = static_cast<float>(c.image_width), height = static_cast<float>(c.image_height);
  for (int v = 0; v < kNumViews; ++v) {
    const auto& dets = in.views[static_cast<size_t>(v)].detections;
    if (dets.size() > static_cast<size_t>(c.objects_per_view[static_cast<size_t>(v)])) {
      return absl::InvalidArgumentError(absl::StrCat(where(), "views[", v, "] has ", dets.size(),
                                                     " detections, the limit is ",
                                                     c.objects_per_view[static_cast<size_t>(v)]));
    }
    for (size_t i = 0; i < dets.size(); ++i) {
      const DetectionInput& d = dets[i];
      auto det = [&] { return absl::StrCat(where(), "views[", v, "].detections[", i, "]"); };
      if (!(d.x1 >= 0 && d.x1 <= d.x2 && d.x2 <= width && d.y1 >= 0 && d.y1 <= d.y2 && d.y2 <= height)) {
        return absl::InvalidArgumentError(absl::StrCat(
            det(), ": box [", d.x1, ", ", d.y1, ", ", d.x2, ", ", d.y2,
            "] must satisfy 0 <= x1 <= x2 <= ", c.image_width, " and 0 <= y1 <= y2 <= ", c.image_height));
      }
      if (!(d.score >= 0 && d.score <= 1)) {
        return absl::InvalidArgumentError(absl::StrCat(det(), ": score ", d.score, " must be in [0, 1]"));
      }
      if (d.features == nullptr) return absl::InvalidArgumentError(absl::StrCat(det(), ": features is null"));
      for (int k = 0; k < c.visual_feature_dim; ++k) {
        if (!std::isfinite(d.features[k])) {
          return absl::InvalidArgumentError(absl::StrCat(det(), ": features[", k, "] is not finite"));
        }
      }
    }
  }
  return absl::OkStatus();
}

// argmax and softmax probability over logits[i] for i in [begin, end) with finite logits
ObjectChoice Choose(const ModelConfig& c, const float* logits, int begin, int end) {
  ObjectChoice best;
  int arg = -1;
  for (int i = begin; i < end; ++i) {
    if (std::isfinite(logits[i]) && (arg < 0 || logits[i] > logits[arg])) arg = i;
  }
  if (arg < 0) return best;
  double sum = 0;
  for (int i = begin; i < end; ++i) {
    if (std::isfinite(logits[i])) sum += std::exp(static_cast<double>(logits[i]) - logits[arg]);
  }
  best.prob = static_cast<float>(1.0 / sum);
  int slot = arg;
  best.view = 0;
  while (slot >= c.objects_per_view[static_cast<size_t>(best.view)])
    slot -= c.objects_per_view[static_cast<size_t>(best.view++)];
  best.index = slot;
  return best;
}

// the packed weight whose panels are deepest (of the int8 ones if `int8`, null if none): it
// sizes the packing scratch, or the int8 input rows
const PackedWeight* LargestKc(const Weights& w, bool int8) {
  const PackedWeight* best = nullptr;
  auto consider = [&](const PackedWeight& p) {
    if (p.int8() == int8 && (best == nullptr || p.kc() > best->kc())) best = &p;
  };
  consider(w.img_projection.p);
  for (const EncoderLayerW& e : w.layers) {
    for (const PackedWeight* p : {&e.q.p, &e.o.p, &e.inter.p, &e.out.p, &e.kv}) consider(*p);
  }
  for (const DecoderLayerW& d : w.decoder) {
    for (const PackedWeight* p : {&d.q.p, &d.kv.p, &d.o.p, &d.ff1.p, &d.ff2.p}) consider(*p);
  }
  for (const PackedWeight* p : {&w.img_embedding.p, &w.action_proj.p, &w.actor.l1.p, &w.next_instruction.l1.p,
                                &w.object.l1.p, &w.decoder_heads, &w.object_heads}) {
    consider(*p);
  }
  if (w.has_receptacle) consider(w.receptacle.l1.p);
  if (w.has_target_actor) {
    consider(w.target_actor.l0.p);
    consider(w.target_actor.l1.p);
  }
  return best;
}

}  // namespace

Model::Model() : impl_(std::make_unique<Impl>()) {}
Model::~Model() = default;

const ModelConfig& Model::config() const { return impl_->config; }
int64_t Model::parameter_count() const { return impl_->w.parameter_count; }
std::string Model::weight_dtype() const { return impl_->w.dtype; }
WeightMode Model::weights() const { return impl_->w.mode; }

const char* WeightModeName(WeightMode mode) { return mode == WeightMode::kInt8 ? "int8" : "fp32"; }

absl::StatusOr<WeightMode> ParseWeightMode(std::string_view name) {
  for (WeightMode m : {WeightMode::kFp32, WeightMode::kInt8}) {
    if (name == WeightModeName(m)) return m;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("weights '", std::string(name), "' is neither fp32 nor int8"));
}

absl::StatusOr<std::unique_ptr<Model>> Model::Load(const std::string& dir, const LoadOptions& options) {
  // an operator's EMBERT_GEMM_KERNEL that cannot be honoured stops the load
  if (const absl::StatusOr<GemmKernel> kernel = GemmKernelFromEnvironment(); !kernel.ok()) {
    return kernel.status();
  }
  std::unique_ptr<Model> m(new Model());
  Impl& impl = *m->impl_;
  auto config = LoadModelConfig(dir + "/config.json");
  if (!config.ok()) return config.status();
  impl.config = std::move(*config);
  const ModelConfig& c = impl.config;
  if (c.hidden_size % 2 != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat(dir, "/config.json: 'hidden_size' (", c.hidden_size, ") must be even"));
  }
  auto tok = Tokenizer::FromVocabFile(dir + "/vocab.txt");
  if (!tok.ok()) return tok.status();
  if (tok->size() > c.vocab_size) {
    return absl::InvalidArgumentError(
        absl::StrCat(dir, "/vocab.txt: ", tok->size(), " tokens exceed 'vocab_size' (", c.vocab_size, ")"));
  }
  impl.tokenizer = std::make_unique<Tokenizer>(std::move(*tok));
  auto file = SafetensorsFile::Open(dir + "/model.safetensors");
  if (!file.ok()) return file.status();
  impl.file = std::move(*file);
  auto w = BindWeights(*impl.file, c, impl.tokenizer->cls_id(), options.weights);
  if (!w.ok()) return absl::InvalidArgumentError(absl::StrCat(dir, "/", w.status().message()));
  impl.w = std::move(*w);
  impl.fingerprint = ConfigFingerprint(c);
  impl.largest_kc = LargestKc(impl.w, false);
  impl.largest_int8 = LargestKc(impl.w, true);
  return m;
}

std::unique_ptr<Workspace> Model::Impl::Acquire() {
  {
    absl::MutexLock lock(&mu);
    if (!pool.empty()) {
      std::unique_ptr<Workspace> ws = std::move(pool.back());
      pool.pop_back();
      return ws;
    }
  }
  return std::make_unique<Workspace>();
}

void Model::Impl::Release(std::unique_ptr<Workspace> ws) {
  absl::MutexLock lock(&mu);
  pool.push_back(std::move(ws));
}

void Model::ReleaseScratch() const {
  std::vector<std::unique_ptr<Workspace>> freed;
  {
    absl::MutexLock lock(&impl_->mu);
    freed.swap(impl_->pool);
  }
  // freed here, outside the lock
}

int Model::scratch_buffers() const {
  absl::MutexLock lock(&impl_->mu);
  return static_cast<int>(impl_->pool.size());
}

absl::StatusOr<Session> Model::NewSession(const std::string& goal,
                                          const std::vector<std::string>& instructions) const {
  if (instructions.empty())
    return absl::InvalidArgumentError("instructions: at least one instruction is required");
  const ModelConfig& c = impl_->config;
  Session session;
  Session::State& s = *session.state_;
  s.config_fingerprint = impl_->fingerprint;
  s.instructions = instructions;
  s.instructions.push_back("stop.");
  // [CLS] goal [SEP] instruction [SEP] must fit whole: the tokenizer would cut it
  const size_t limit = static_cast<size_t>(c.max_text_length);
  const size_t goal_tokens = impl_->tokenizer->Encode(goal).size();
  for (size_t i = 0; i < s.instructions.size(); ++i) {
    const size_t instruction_tokens = impl_->tokenizer->Encode(s.instructions[i]).size();
    const size_t tokens = goal_tokens + instruction_tokens + 3;
    if (tokens <= limit) continue;
    const std::string which =
        i + 1 == s.instructions.size() ? std::string("\"stop.\"") : absl::StrCat("instructions[", i, "]");
    return absl::InvalidArgumentError(
        absl::StrCat("[CLS] goal [SEP] ", which, " [SEP] is ", tokens, " tokens (goal ", goal_tokens,
                     ", instruction ", instruction_tokens, "); the model's max_text_length is ", limit));
  }
  size_t max_len = 0;
  for (const std::string& ins : s.instructions) {
    s.tokens.push_back(impl_->tokenizer->EncodePair(goal, ins, c.max_text_length));
    max_len = std::max(max_len, s.tokens.back().ids.size());
  }
  s.prev_action = c.num_actions();  // START
  // reserve the language cache for the longest instruction so later passes do not allocate
  s.text_inputs.reserve(static_cast<size_t>(c.num_hidden_layers) * (max_len - 1) * c.hidden_size);
  s.sep_state.reserve(static_cast<size_t>(c.hidden_size));
  s.mem_kv.assign(
      static_cast<size_t>(c.decoder_layers) * 2 * c.decoder_mem_len * c.decoder_heads * c.decoder_head_dim,
      0.0f);
  return session;
}

absl::Status Model::Prefill(Session& session) const {
  if (session.state_ == nullptr || session.state_->config_fingerprint != impl_->fingerprint) {
    return absl::InvalidArgumentError("session is empty or belongs to a model with another config");
  }
  Session::State& s = *session.state_;
  if (s.cache_instruction == s.instruction) return absl::OkStatus();
  std::unique_ptr<Workspace> ws = impl_->Acquire();
  ws->Ensure(impl_->config, impl_->largest_kc, impl_->largest_int8, 1);
  impl_->LanguagePass(s, *ws);
  impl_->Release(std::move(ws));
  return absl::OkStatus();
}

absl::Status Model::Step(Session& session, const StepInput& input, StepOutput* out) const {
  Session* sessions[1] = {&session};
  absl::Status status;
  absl::Status batch = StepBatch(sessions, std::span<const StepInput>(&input, 1),
                                 std::span<StepOutput>(out, 1), std::span<absl::Status>(&status, 1));
  return batch.ok() ? status : batch;
}

namespace {

// The first value of batch session i's step that is not finite, as (what, index; -1 for a
// scalar), or (nullptr, -1): the outputs a caller reads and the state h_t.
std::pair<const char*, int> FirstNonFinite(const ModelConfig& c, const Workspace& ws, int i,
                                           bool receptacle) {
  const int na = c.num_actions();
  const float* al = ws.action_logits.data() + static_cast<size_t>(i) * na;
  for (int a = 0; a < na; ++a) {
    if (!std::isfinite(al[a])) return {"action_logits", a};
  }
  if (!std::isfinite(ws.next_logit[static_cast<size_t>(i)])) return {"next_instruction_logit", -1};
  const float* ht = ws.h_t.data() + static_cast<size_t>(i) * c.hidden_size;
  for (int k = 0; k < c.hidden_size; ++k) {
    if (!std::isfinite(ht[k])) return {"state", k};
  }
  for (int d = ws.det_offset[static_cast<size_t>(i)]; d < ws.det_offset[static_cast<size_t>(i) + 1]; ++d) {
    const int slot = ws.det_slot[static_cast<size_t>(d)];
    if (!std::isfinite(ws.obj_logits[static_cast<size_t>(d)])) return {"object_logits", slot};
    if (receptacle && !std::isfinite(ws.recep_logits[static_cast<size_t>(d)]))
      return {"receptacle_logits", slot};
    for (int t = 0; t < c.object_tags; ++t) {
      if (!std::isfinite(ws.tag_probs[static_cast<size_t>(d) * c.object_tags + t]))
        return {"object tags", slot};
    }
  }
  return {nullptr, -1};
}

}  // namespace

namespace {

constexpr size_t kMaxBatch = 256;

// INVALID_ARGUMENT unless StepBatch's four spans have one size, at most kMaxBatch.
absl::Status CheckBatchSizes(size_t sessions, size_t inputs, size_t outputs, size_t statuses) {
  if (sessions != inputs || sessions != outputs || sessions != statuses) {
    return absl::InvalidArgumentError(absl::StrCat("StepBatch: ", sessions, " sessions, ", inputs,
                                                   " inputs, ", outputs, " outputs and ", statuses,
                                                   " statuses must match"));
  }
  if (sessions > kMaxBatch) {
    return absl::InvalidArgumentError(
        absl::StrCat("StepBatch: ", sessions, " sessions exceed the limit of ", kMaxBatch));
  }
  return absl::OkStatus();
}

// INVALID_ARGUMENT unless the last of `states` (batch session i of b) was made by the model
// of `fingerprint`, is none of the earlier ones, and its input is valid.
absl::Status CheckBatchEntry(const ModelConfig& c, uint64_t fingerprint,
                             std::span<Session::State* const> states, const StepInput& in, int b) {
  const int i = static_cast<int>(states.size()) - 1;
  const Session::State* s = states.back();
  if (s->config_fingerprint != fingerprint) {
    return absl::InvalidArgumentError(
        absl::StrCat("sessions[", i, "] belongs to a model with another config"));
  }
  for (int j = 0; j < i; ++j) {
    if (states[static_cast<size_t>(j)] == s) {
      return absl::InvalidArgumentError(
          absl::StrCat("sessions[", j, "] and sessions[", i, "] are the same session"));
    }
  }
  return ValidateInput(c, in, b > 1 ? i : -1);
}

// o's action logits, their softmax and argmax from batch session i's row
void WriteActions(const ModelConfig& c, const Workspace& ws, int i, StepOutput& o) {
  const int na = c.num_actions();
  const float* al = ws.action_logits.data() + static_cast<size_t>(i) * na;
  o.action_logits.assign(al, al + na);
  o.action_probs.resize(static_cast<size_t>(na));
  const float mx = *std::max_element(al, al + na);
  double sum = 0;
  for (int a = 0; a < na; ++a) sum += std::exp(static_cast<double>(al[a]) - mx);
  for (int a = 0; a < na; ++a)
    o.action_probs[static_cast<size_t>(a)] =
        static_cast<float>(std::exp(static_cast<double>(al[a]) - mx) / sum);
  o.action = static_cast<int>(std::max_element(al, al + na) - al);
}

// o's object and receptacle logits in slot order, the choices among them and the tags
void WriteObjects(const ModelConfig& c, const Workspace& ws, int i, bool receptacle, StepOutput& o) {
  const int n = c.total_objects();
  const int d0 = ws.det_offset[static_cast<size_t>(i)], d1 = ws.det_offset[static_cast<size_t>(i) + 1];
  // padded slots get -inf; the real detections' logits go to their slots
  o.object_logits.assign(static_cast<size_t>(n), -INFINITY);
  o.receptacle_logits.assign(receptacle ? static_cast<size_t>(n) : 0, -INFINITY);
  for (int d = d0; d < d1; ++d) {
    const size_t slot = static_cast<size_t>(ws.det_slot[static_cast<size_t>(d)]);
    o.object_logits[slot] = ws.obj_logits[static_cast<size_t>(d)];
    if (receptacle) o.receptacle_logits[slot] = ws.recep_logits[static_cast<size_t>(d)];
  }
  o.object = Choose(c, o.object_logits.data(), 0, c.objects_per_view[0]);
  o.navigation_target = Choose(c, o.object_logits.data(), 0, n);
  o.receptacle = receptacle ? Choose(c, o.receptacle_logits.data(), 0, n) : ObjectChoice{};
  o.object_tags.assign(c.object_tags > 0 ? static_cast<size_t>(n) : 0, -1);
  for (int d = d0; c.object_tags > 0 && d < d1; ++d) {
    const float* p = ws.tag_probs.data() + static_cast<size_t>(d) * c.object_tags;
    o.object_tags[static_cast<size_t>(ws.det_slot[static_cast<size_t>(d)])] =
        static_cast<int>(std::max_element(p, p + c.object_tags) - p);
  }
}

// o's step, instruction and state from batch session i, then the session moves on:
// the next instruction when o advances, o's action as the previous one, one step more
void WriteStepAndAdvance(const ModelConfig& c, const Workspace& ws, int i, Session::State& s, StepOutput& o) {
  o.step = s.step;
  o.instruction_index = s.instruction;
  o.next_instruction_logit = ws.next_logit[static_cast<size_t>(i)];
  o.next_instruction_prob =
      static_cast<float>(1.0 / (1.0 + std::exp(-static_cast<double>(o.next_instruction_logit))));
  const bool last_instruction = s.instruction + 1 >= static_cast<int>(s.instructions.size());
  o.advanced = o.next_instruction_prob > c.next_instruction_threshold && !last_instruction;
  const float* ht = ws.h_t.data() + static_cast<size_t>(i) * c.hidden_size;
  o.state.assign(ht, ht + c.hidden_size);
  if (o.advanced) ++s.instruction;
  s.prev_action = o.action;
  ++s.step;
}

}  // namespace

void Model::Impl::Forward(std::span<Session::State* const> batch, std::span<const StepInput> inputs,
                          Workspace& ws) const {
  ws.Ensure(config, largest_kc, largest_int8, static_cast<int>(batch.size()));
  for (Session::State* s : batch) {
    if (s->cache_instruction != s->instruction) LanguagePass(*s, ws);
  }
  ObjectInput(inputs, ws);
  VisualPass(batch, ws);
  DecoderStep(batch, ws);
  Heads(static_cast<int>(batch.size()), ws);
}

absl::Status Model::Impl::Finish(Session::State& s, int i, const Workspace& ws, StepOutput& o) const {
  // a value that is not finite never leaves the model nor stays in the session's memory
  auto [what, index] = FirstNonFinite(config, ws, i, w.has_receptacle);
  if (what == nullptr && !NewMemoryIsFinite(s)) what = "new memory entry";
  if (what != nullptr) {
    UndoDecoderStep(s, i, ws);
    return absl::InternalError(absl::StrCat("the step's ", what,
                                            index >= 0 ? absl::StrCat("[", index, "]") : std::string(),
                                            " is not finite; the session is left as it was before the step"));
  }
  WriteActions(config, ws, i, o);
  WriteObjects(config, ws, i, w.has_receptacle, o);
  WriteStepAndAdvance(config, ws, i, s, o);
  return absl::OkStatus();
}

absl::Status Model::StepBatch(std::span<Session* const> sessions, std::span<const StepInput> inputs,
                              std::span<StepOutput> outputs, std::span<absl::Status> statuses) const {
  if (absl::Status st = CheckBatchSizes(sessions.size(), inputs.size(), outputs.size(), statuses.size());
      !st.ok())
    return st;
  if (sessions.empty()) return absl::OkStatus();
  std::array<Session::State*, kMaxBatch> states;
  const int b = static_cast<int>(sessions.size());
  for (int i = 0; i < b; ++i) {
    Session* s = sessions[static_cast<size_t>(i)];
    if (s == nullptr || s->state_ == nullptr)
      return absl::InvalidArgumentError(absl::StrCat("sessions[", i, "] is empty"));
    states[static_cast<size_t>(i)] = s->state_.get();
    std::span<Session::State* const> so_far(states.data(), static_cast<size_t>(i) + 1);
    if (absl::Status st =
            CheckBatchEntry(impl_->config, impl_->fingerprint, so_far, inputs[static_cast<size_t>(i)], b);
        !st.ok())
      return st;
  }
  std::span<Session::State* const> batch(states.data(), static_cast<size_t>(b));
  std::unique_ptr<Workspace> ws = impl_->Acquire();
  impl_->Forward(batch, inputs, *ws);
  for (int i = 0; i < b; ++i) {
    statuses[static_cast<size_t>(i)] =
        impl_->Finish(*states[static_cast<size_t>(i)], i, *ws, outputs[static_cast<size_t>(i)]);
  }
  impl_->Release(std::move(ws));
  return absl::OkStatus();
}

namespace {

// INVALID_ARGUMENT unless the session was made by this model.
absl::Status CheckSession(const Session::State* s, uint64_t fingerprint) {
  if (s == nullptr) return absl::InvalidArgumentError("session is empty");
  if (s->config_fingerprint != fingerprint) {
    return absl::InvalidArgumentError("session belongs to a model with another config");
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status Model::SetPrevious(Session& session, int action) const {
  if (absl::Status st = CheckSession(session.state_.get(), impl_->fingerprint); !st.ok()) return st;
  Session::State& s = *session.state_;
  const int na = impl_->config.num_actions();
  if (action < 0 || action >= na) {
    return absl::InvalidArgumentError(
        absl::StrCat("SetPrevious: action = ", action, " is outside [0, ", na, ")"));
  }
  if (s.step == 0) return absl::FailedPreconditionError("SetPrevious: the session has taken no step yet");
  s.prev_action = action;
  return absl::OkStatus();
}

absl::Status Model::SetInstruction(Session& session, int index) const {
  if (absl::Status st = CheckSession(session.state_.get(), impl_->fingerprint); !st.ok()) return st;
  Session::State& s = *session.state_;
  const int n = static_cast<int>(s.instructions.size());
  if (index < 0 || index >= n) {
    return absl::InvalidArgumentError(absl::StrCat("SetInstruction: index = ", index,
                                                   " is outside the session's [0, ", n, ") instructions"));
  }
  s.instruction = index;
  return absl::OkStatus();
}

}  // namespace embert::model
