// The model's tensors, bound by their released names (DESIGN §3) from a
// safetensors file and checked against the config. F32 tensors point into the
// mapped file; F16/BF16 ones are converted once into owned buffers. Under
// WeightMode::kInt8 the layers that may run int8 (kInt8Able in weights.cc,
// docs/model.md) get int8 codes and per-row scales: the file's own (an I8
// `NAME.weight` with an F32 `NAME.weight_scale` [out]) or quantised at load.
#ifndef EMBERT_MODEL_SRC_WEIGHTS_H_
#define EMBERT_MODEL_SRC_WEIGHTS_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "embert/model/config.h"
#include "embert/model/model.h"
#include "embert/model/safetensors.h"
#include "gemm.h"

namespace embert::model {

struct LinearW {
  const float* w = nullptr;      // [out, in] row-major, as stored (null if stored as int8)
  const int8_t* q = nullptr;     // int8 codes [out, in] when the layer runs int8 (qgemm.h) ...
  const float* scale = nullptr;  // ... with their per-row scales [out]
  const float* b = nullptr;      // [out] or null
  int out = 0, in = 0;
  PackedWeight p;  // w (or q) packed for the kernels
};

struct NormW {
  const float* g = nullptr;
  const float* b = nullptr;
};

struct EncoderLayerW {
  LinearW q, k, v, o, inter, out;
  NormW attn_ln, out_ln;
  PackedWeight kv;             // [k; v] stacked: [2h, h]
  std::vector<float> kv_bias;  // [2h]
};

struct DecoderLayerW {
  LinearW q, kv, o, r, ff1, ff2;    // q, kv, o, r have no bias
  const float* r_w_bias = nullptr;  // [heads, head_dim]
  const float* r_r_bias = nullptr;
  NormW attn_ln, ff_ln;
  std::vector<float> rel;  // [mem_len, heads*head_dim]: r_net(sinusoid(d)) for distance d
};

struct HeadW {
  LinearW l0, l1;  // Linear(h, h) -> GELU -> Linear(h, out)
};

struct Weights {
  const float* word_emb = nullptr;  // [vocab, h]
  const float* pos_emb = nullptr;   // [max_pos, h]
  const float* type_emb = nullptr;  // [types, h]
  NormW emb_ln;
  std::vector<EncoderLayerW> layers;
  LinearW img_projection, img_embedding;
  // config object_tags > 0: [tags, d_f] with bias, then [h, tags] without
  LinearW tag_classifier, tag_embedding;
  const float* action_table = nullptr;  // [num_actions + 2, d_embed]
  LinearW action_proj;                  // [h, d_embed], no bias
  std::vector<DecoderLayerW> decoder;
  LinearW condition;
  HeadW actor, next_instruction, object, receptacle;
  bool has_receptacle = false;
  HeadW target_actor;  // config actor_reads_target: reads the pooled chosen object row
  bool has_target_actor = false;
  // first layers of the heads that read the same rows, stacked
  PackedWeight decoder_heads;  // [actor.0; start_instr.0; condition]: [3h, h]
  std::vector<float> decoder_heads_bias;
  PackedWeight object_heads;  // [obj.0; receptacle.0]: [2h, h] (or [h, h])
  std::vector<float> object_heads_bias;

  std::vector<float> cls_embedding;  // [h]: LN(word[CLS] + pos[0] + type[0])
  int64_t parameter_count = 0;
  std::string dtype;  // of the float tensors: "F32", "F16", "BF16" or "mixed"
  WeightMode mode = WeightMode::kFp32;
  std::vector<std::vector<float>> owned;
  std::vector<std::vector<int8_t>> owned_codes;  // weights quantised at load
};

// Binds every tensor the config implies; refuses missing, extra or mis-shaped
// tensors with an error naming the tensor and the expected shape, an I8 weight
// of a layer that runs fp32, and an I8 weight under WeightMode::kFp32.
absl::StatusOr<Weights> BindWeights(const SafetensorsFile& file, const ModelConfig& config, int cls_id,
                                    WeightMode mode);

}  // namespace embert::model

#endif  // EMBERT_MODEL_SRC_WEIGHTS_H_
