// Model::Impl and the passes of one step, shared by the model's .cc files.
#ifndef EMBERT_MODEL_SRC_MODEL_IMPL_H_
#define EMBERT_MODEL_SRC_MODEL_IMPL_H_

#include <memory>
#include <span>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "embert/model/model.h"
#include "embert/model/safetensors.h"
#include "embert/model/tokenizer.h"
#include "gemm.h"
#include "session_state.h"
#include "weights.h"

namespace embert::model {

// Buffers for one step of up to `sessions` sessions; grown on demand and reused.
struct Workspace {
  GemmContext gemm;
  int sessions = 0;
  int text_rows = 0;  // capacity in text rows over all sessions
  int reserved_threads = 0;

  std::vector<float> x, q, k, ctx, tmp, inter;  // encoder rows; k holds keys | values
  std::vector<float> feats, proj;               // object input, real detections only
  std::vector<float> tag_probs, tag_rows;       // object_tags: [D, tags], [D, h]
  std::vector<float> scores;                    // per thread
  std::vector<float> dec_x, dec_q, dec_kv, dec_vec, dec_tmp, dec_inner, dec_scores, h_t;
  std::vector<float> head_tmp, stateful, obj_hidden, action_logits, next_logit, obj_logits, recep_logits;
  // what DecoderStep overwrote, to undo a session's step whose values were not finite:
  // [B, decoder_layers, 2 (k, v), hd] the memory slot's old keys/values, [B] the old mem_filled
  std::vector<float> mem_undo;
  std::vector<int> mem_filled_undo;
  // actor_reads_target: [N] one session's choice, [B, h] pooled rows, [B, h], [B, A]
  std::vector<float> target_prob, target_row, target_hidden, target_logits;
  std::vector<int> text_offset;  // [B + 1] text rows of session s start at vis rows + text_offset[s]
  std::vector<int> vis_offset;   // [B + 1] first visual row (CLS) of session s
  std::vector<int> det_offset;   // [B + 1] first detection of session s in the compact rows
  std::vector<int> det_slot;     // [D] slot (front..left order) of each compact detection

  // language pass (one session at a time)
  std::vector<float> lx, lq, lk, lctx, ltmp, linter, lscores;

  // largest, largest_int8: the fp32 and int8 packed weights with the largest kc (size
  // the packing buffers and the quantised rows; either may be null)
  void Ensure(const ModelConfig& c, const PackedWeight* largest, const PackedWeight* largest_int8,
              int sessions);
};

struct Model::Impl {
  ModelConfig config;
  std::unique_ptr<SafetensorsFile> file;
  std::unique_ptr<Tokenizer> tokenizer;
  Weights w;
  uint64_t fingerprint = 0;
  const PackedWeight* largest_kc = nullptr;    // of the fp32 weights (null if none)
  const PackedWeight* largest_int8 = nullptr;  // of the int8 weights (null if none)

  absl::Mutex mu;
  std::vector<std::unique_ptr<Workspace>> pool ABSL_GUARDED_BY(mu);

  std::unique_ptr<Workspace> Acquire();
  void Release(std::unique_ptr<Workspace> ws);

  // One step of `batch` (inputs[i] for batch[i]) into ws: the language pass where an
  // instruction is not cached, the object input, the visual pass, the decoder and the heads.
  void Forward(std::span<Session::State* const> batch, std::span<const StepInput> inputs,
               Workspace& ws) const;
  // Batch session i's result after Forward: o written and the session advanced, or, where a
  // value is not finite, INTERNAL and the session as it was before the step.
  absl::Status Finish(Session::State& s, int i, const Workspace& ws, StepOutput& o) const;

  // passes (encoder.cc, decoder.cc, heads.cc)
  void LanguagePass(Session::State& s, Workspace& ws) const;
  void ObjectInput(std::span<const StepInput> inputs, Workspace& ws) const;
  void VisualPass(std::span<Session::State* const> states, Workspace& ws) const;
  // Writes each session's new memory entry into its oldest slot (keeping the old
  // one in ws.mem_undo) and advances its ring.
  void DecoderStep(std::span<Session::State* const> states, Workspace& ws) const;
  // Whether every key and value DecoderStep just wrote for `state` is finite.
  bool NewMemoryIsFinite(const Session::State& state) const;
  // Puts back what DecoderStep overwrote for batch session s: its ring as before the step.
  void UndoDecoderStep(Session::State& state, int s, const Workspace& ws) const;
  void Heads(int sessions, Workspace& ws) const;
  // actor_reads_target: adds target_actor(the object scorer's soft choice) to the action logits
  void TargetActor(int sessions, Workspace& ws) const;
};

// rows of the visual pass per session: CLS and the object slots
inline int VisualRows(const ModelConfig& c) { return 1 + c.total_objects(); }

}  // namespace embert::model

#endif  // EMBERT_MODEL_SRC_MODEL_IMPL_H_
