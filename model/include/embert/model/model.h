// The EmBERT model: load a model folder once, then step many sessions.
//
//   auto model = embert::model::Model::Load("models/embert-small");
//   auto session = (*model)->NewSession(goal, instructions);
//   embert::model::StepOutput out;
//   absl::Status st = (*model)->Step(*session, input, &out);
//
// A Model is immutable after Load and safe to use from many threads at once.
// A Session is not thread-safe: callers apply one session's steps in order.
#ifndef EMBERT_MODEL_MODEL_H_
#define EMBERT_MODEL_MODEL_H_

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "embert/model/config.h"
#include "embert/model/gemm_kernel.h"

namespace embert::model {

// Views of a panorama, in this order (DESIGN §3).
enum View : int { kFront = 0, kRight = 1, kBack = 2, kLeft = 3 };
inline constexpr int kNumViews = 4;
// Yaw of each view relative to the agent's heading, in degrees clockwise.
inline constexpr std::array<float, kNumViews> kViewYawOffsetDeg = {0.0f, 90.0f, 180.0f, 270.0f};

// One detection as the model sees it. Pixel coordinates in a
// config.image_width x config.image_height frame.
struct DetectionInput {
  float x1 = 0, y1 = 0, x2 = 0, y2 = 0;  // box, x1 <= x2, y1 <= y2
  float score = 0;                       // [0, 1]
  const float* features = nullptr;       // config.visual_feature_dim floats, owned by the caller
};

// The detections of one view; at most config.objects_per_view[v].
struct ViewInput {
  std::span<const DetectionInput> detections;
};

// Everything the model reads at one step besides the session.
struct StepInput {
  std::array<ViewInput, kNumViews> views;  // front, right, back, left
  float agent_yaw_deg = 0;                 // heading of the front view
  float camera_horizon_deg = 30;           // positive looks down
};

// A chosen detection: which view and which detection in it, with its probability.
// view == -1 when there was no candidate.
struct ObjectChoice {
  int view = -1;
  int index = -1;
  float prob = 0;
};

// What one step produced. Callers may reuse one StepOutput across steps; its
// vectors keep their capacity so the step path does not allocate.
struct StepOutput {
  int step = 0;                          // 0-based index of this step in the session
  int action = 0;                        // index into config.actions
  std::vector<float> action_logits;      // [num_actions]
  std::vector<float> action_probs;       // [num_actions], softmax of action_logits
  ObjectChoice object;                   // interaction target: front-view candidates only
  ObjectChoice navigation_target;        // argmax over all real detections
  ObjectChoice receptacle;               // parent receptacle of the target (if the model has the head)
  std::vector<float> object_logits;      // [total_objects], slot order front..left, padded slots -inf
  std::vector<float> receptacle_logits;  // [total_objects] or empty
  // [total_objects]: each detection's likeliest tag class (config object_tags),
  // -1 in padded slots; empty without tags
  std::vector<int> object_tags;
  float next_instruction_logit = 0;
  float next_instruction_prob = 0;
  int instruction_index = 0;  // instruction used for this step
  bool advanced = false;      // true when the next step moves to instruction_index + 1
  std::vector<float> state;   // h_t [hidden], for parity checks
};

// How the model's large linear layers compute (docs/model.md, "int8 inference"):
// kFp32 on the fp32 kernels; kInt8 on int8 weights (per output row, symmetric)
// and activations quantised per row at run time, int32 sums dequantised to fp32.
// Softmax, layer norms, the attention products, the decoder's memory attention
// and the layers docs/model.md lists as fp32 stay fp32 in both.
enum class WeightMode { kFp32, kInt8 };

// "fp32" or "int8".
const char* WeightModeName(WeightMode mode);
// The mode of that name; INVALID_ARGUMENT naming the value and the names otherwise.
absl::StatusOr<WeightMode> ParseWeightMode(std::string_view name);

// Options of Model::Load.
struct LoadOptions {
  // kInt8 uses a folder's int8 weights (I8 NAME.weight with F32 NAME.weight_scale)
  // as they are and quantises float ones at load; kFp32 refuses a folder that
  // ships int8 weights (it has no fp32 weights to run).
  WeightMode weights = WeightMode::kFp32;
};

// Per-session state: instructions and their tokens, the instruction pointer,
// the previous action, the language-pass cache, and the decoder's state memory
// and its cached keys/values. What a policy keeps between steps (the last
// probabilities, the objects tried) is the policy's (embert/policy).
class Session {
 public:
  Session();
  ~Session();
  Session(Session&&) noexcept;
  Session& operator=(Session&&) noexcept;
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  int step() const;               // network steps taken so far
  int instruction_index() const;  // instruction the next step uses
  int num_instructions() const;   // including the appended "stop."
  size_t bytes() const;           // memory held by this session's state

  // Serialises the whole state; Model::RestoreSession gives back a session
  // whose future outputs are bit-identical to this one's.
  std::string Serialize() const;

  struct State;  // defined by the model implementation

 private:
  friend class Model;
  std::unique_ptr<State> state_;
};

class Model {
 public:
  // Loads config.json, model.safetensors (memory-mapped and validated) and
  // vocab.txt from `dir`. Returns a clear error naming the file, the tensor or
  // the key on any problem.
  static absl::StatusOr<std::unique_ptr<Model>> Load(const std::string& dir, const LoadOptions& options = {});

  ~Model();
  Model(const Model&) = delete;
  Model& operator=(const Model&) = delete;

  const ModelConfig& config() const;
  int64_t parameter_count() const;
  // "F32", "F16" or "BF16": the float tensors as stored on disk (int8 weights
  // and their scales aside); "mixed" for more than one
  std::string weight_dtype() const;
  WeightMode weights() const;  // how the linear layers compute (LoadOptions)

  // Tokenises `goal` and each instruction; appends the literal "stop." as the
  // last instruction. INVALID_ARGUMENT if there are no instructions, or if
  // [CLS] goal [SEP] instruction [SEP] of some instruction is longer than
  // config.max_text_length tokens (the message says which and how long).
  absl::StatusOr<Session> NewSession(const std::string& goal,
                                     const std::vector<std::string>& instructions) const;

  // Rebuilds a session from Session::Serialize() bytes; refuses bytes from a
  // model with a different config.
  absl::StatusOr<Session> RestoreSession(const std::string& bytes) const;

  // Runs the language pass for the session's current instruction unless it is
  // cached (Step does this on demand when the instruction changes); lets a
  // caller take that cost at session creation instead of the first step.
  absl::Status Prefill(Session& session) const;

  // Runs one step. INVALID_ARGUMENT (session untouched) if the input breaks a
  // limit of the config. INTERNAL naming the value (session untouched: its
  // memory, instruction pointer, previous action and step count are as before
  // the call; `*out` unspecified) when a value of the step is not finite (NaN
  // or infinite): an output, the state h_t or the memory entry the step would
  // keep. No heap allocation after the first step of a thread, unless the
  // step fails.
  absl::Status Step(Session& session, const StepInput& input, StepOutput* out) const;

  // Runs one step for each session, sharing each weight read across them.
  // sessions, inputs, outputs and statuses have the same length; sessions are
  // distinct. The returned status is the batch's: INVALID_ARGUMENT, with no
  // session touched, for mismatched lengths or an input that breaks a limit.
  // Otherwise statuses[i] is what Step() on session i alone would return
  // (OK, or INTERNAL for a value that is not finite, that session untouched)
  // and each OK output equals Step()'s.
  absl::Status StepBatch(std::span<Session* const> sessions, std::span<const StepInput> inputs,
                         std::span<StepOutput> outputs, std::span<absl::Status> statuses) const;

  // Tells the session that the action carried out after its last step was
  // `action` (an index into config.actions), not the one the step chose: a
  // policy revised it, or another controller (an expert, in DAgger data
  // collection) acted. The next step reads it as the previous action. Not a
  // step. INVALID_ARGUMENT if `action` is out of range; FAILED_PRECONDITION
  // before the first step.
  absl::Status SetPrevious(Session& session, int action) const;

  // Moves the session's instruction pointer to instruction `index` (0-based,
  // "stop." included): the next step uses it, as if the session had advanced
  // there by itself. Not a step. INVALID_ARGUMENT if out of range.
  absl::Status SetInstruction(Session& session, int index) const;

  // Frees the step buffers kept for reuse between steps (a few MB per
  // concurrent batch); the next step allocates them again. For a server with
  // nothing left to step, so that its memory goes back to the start level.
  // Safe to call while other threads step.
  void ReleaseScratch() const;
  // How many step buffers are kept for reuse (one per batch that ran at once).
  int scratch_buffers() const;

 private:
  Model();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Sets the threads used for matrix products (OpenMP / Eigen) in this process.
void SetModelThreads(int threads);

}  // namespace embert::model

#endif  // EMBERT_MODEL_MODEL_H_
