#include "weights.h"

#include <cmath>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "gemm.h"
#include "ops.h"

namespace embert::model {
namespace {

// Binder::Lin's flags, named
constexpr bool kBias = true, kNoBias = false;
constexpr bool kInt8Able = true;  // one of the layers that run int8 under WeightMode::kInt8

class Binder {
 public:
  Binder(const SafetensorsFile& f, Weights* w) : f_(f), w_(w) {}

  // the tensor `name` of that shape (counted as parameters unless a scale), or null and
  // the error in status_
  const TensorInfo* Find(const std::string& name, const std::vector<int64_t>& shape) {
    if (!status_.ok()) return nullptr;
    const TensorInfo* t = f_.Find(name);
    if (t == nullptr) {
      status_ = absl::InvalidArgumentError(absl::StrCat("model.safetensors: tensor '", name,
                                                        "' is missing (expected shape [",
                                                        absl::StrJoin(shape, ", "), "])"));
      return nullptr;
    }
    if (t->shape != shape) {
      status_ = absl::InvalidArgumentError(absl::StrCat("model.safetensors: tensor '", name, "' has shape [",
                                                        absl::StrJoin(t->shape, ", "), "], expected [",
                                                        absl::StrJoin(shape, ", "), "]"));
      return nullptr;
    }
    used_.insert(name);
    return t;
  }

  absl::Status DTypeError(const TensorInfo& t, const char* expected) {
    return absl::InvalidArgumentError(absl::StrCat("model.safetensors: tensor '", t.name, "' has dtype ",
                                                   DTypeName(t.dtype), ", expected ", expected));
  }

  const float* Get(const std::string& name, const std::vector<int64_t>& shape) {
    const TensorInfo* t = Find(name, shape);
    if (t == nullptr) return nullptr;
    if (t->dtype != DType::kF32 && t->dtype != DType::kF16 && t->dtype != DType::kBF16) {
      status_ = DTypeError(*t, "F32, F16 or BF16");
      return nullptr;
    }
    w_->parameter_count += t->numel();
    dtypes_.insert(DTypeName(t->dtype));
    if (t->dtype == DType::kF32 && reinterpret_cast<uintptr_t>(t->data) % alignof(float) == 0) {
      return reinterpret_cast<const float*>(t->data);
    }
    w_->owned.emplace_back(static_cast<size_t>(t->numel()));
    SafetensorsFile::ToFloat(*t, w_->owned.back());
    return w_->owned.back().data();
  }

  // the I8 codes `name` [out, in] and the F32 scales `name`_scale [out] of an int8 weight
  void GetInt8(const std::string& name, LinearW* l) {
    const TensorInfo* t = Find(name, {l->out, l->in});
    const TensorInfo* s = Find(name + "_scale", {l->out});
    if (t == nullptr || s == nullptr) return;
    if (s->dtype != DType::kF32) {
      status_ = DTypeError(*s, "F32 (the scales of an I8 weight)");
      return;
    }
    w_->parameter_count += t->numel();
    l->q = reinterpret_cast<const int8_t*>(t->data);
    w_->owned.emplace_back(static_cast<size_t>(l->out));
    SafetensorsFile::ToFloat(*s, w_->owned.back());
    l->scale = w_->owned.back().data();
  }

  // A linear layer; `int8`: one of the layers that run int8 under WeightMode::kInt8
  // (their weight may be stored as I8 with scales, or is quantised here).
  LinearW Lin(const std::string& prefix, int out, int in, bool bias = kBias, bool int8 = !kInt8Able) {
    LinearW l;
    l.out = out;
    l.in = in;
    const std::string name = prefix + ".weight";
    const TensorInfo* t = f_.Find(name);
    if (t != nullptr && t->dtype == DType::kI8 && status_.ok()) {
      if (!int8) {
        status_ = absl::InvalidArgumentError(
            absl::StrCat("model.safetensors: tensor '", name,
                         "' is I8, but this layer runs in fp32 (docs/model.md lists "
                         "the layers that may be int8)"));
      } else if (w_->mode != WeightMode::kInt8) {
        status_ =
            absl::InvalidArgumentError(absl::StrCat("model.safetensors: tensor '", name,
                                                    "' is I8: the folder ships int8 weights, load it with "
                                                    "weights = int8"));
      }
      GetInt8(name, &l);
    } else {
      l.w = Get(name, {out, in});
      if (int8 && w_->mode == WeightMode::kInt8 && l.w != nullptr) Quantize(&l);
    }
    if (bias) l.b = Get(prefix + ".bias", {out});
    return l;
  }

  // quantises l's float weight at load, as train/embert/quantize.py does (qgemm.h)
  void Quantize(LinearW* l) {
    w_->owned_codes.emplace_back(static_cast<size_t>(l->out) * l->in);
    w_->owned.emplace_back(static_cast<size_t>(l->out));
    QuantizeWeightRows(l->w, l->out, l->in, w_->owned_codes.back().data(), w_->owned.back().data());
    l->q = w_->owned_codes.back().data();
    l->scale = w_->owned.back().data();
  }

  NormW Norm(const std::string& prefix, int n) {
    return NormW{Get(prefix + ".weight", {n}), Get(prefix + ".bias", {n})};
  }

  // Linear(h, h) -> GELU -> Linear(h, out); `int8`: the hidden layer may run int8 (the output
  // layer, the logits, stays fp32)
  HeadW Head(const std::string& prefix, int h, int out, bool int8) {
    return HeadW{Lin(prefix + "._linear_layers.0", h, h, kBias, int8),
                 Lin(prefix + "._linear_layers.1", out, h)};
  }

  absl::Status Finish() {
    if (!status_.ok()) return status_;
    for (const TensorInfo& t : f_.tensors()) {
      if (!used_.contains(t.name)) {
        return absl::InvalidArgumentError(
            absl::StrCat("model.safetensors: unexpected tensor '", t.name, "' for this config.json"));
      }
    }
    w_->dtype = dtypes_.size() == 1 ? *dtypes_.begin() : "mixed";
    return absl::OkStatus();
  }

 private:
  const SafetensorsFile& f_;
  Weights* w_;
  absl::Status status_;
  std::set<std::string> used_;
  std::set<std::string> dtypes_;
};

// r_net applied to the sinusoids of distances 0..mem_len-1, as torch computes them in float32
void RelativePositions(const ModelConfig& c, DecoderLayerW* d) {
  const int h = c.hidden_size;
  const int m = c.decoder_mem_len;
  const int hd = c.decoder_heads * c.decoder_head_dim;
  std::vector<float> sinusoid(static_cast<size_t>(m) * h);
  for (int dist = 0; dist < m; ++dist) {
    for (int i = 0; i < h / 2; ++i) {
      const float e = static_cast<float>(2 * i) / static_cast<float>(h);
      const float inv_freq = 1.0f / std::pow(10000.0f, e);
      const float arg = static_cast<float>(dist) * inv_freq;
      sinusoid[static_cast<size_t>(dist) * h + i] = std::sin(arg);
      sinusoid[static_cast<size_t>(dist) * h + h / 2 + i] = std::cos(arg);
    }
  }
  d->rel.assign(static_cast<size_t>(m) * hd, 0.0f);
  GemmContext ctx;
  ctx.EnsureThreads(1);
  GemmNT(m, hd, h, sinusoid.data(), h, d->r.w, h, d->rel.data(), hd, 1.0f, &ctx.threads[0]);
}

// l's weight (int8 if l runs int8) packed for the kernels; ls stacked along out, all int8 or all fp32
PackedWeight PackStack(std::initializer_list<const LinearW*> ls) {
  std::vector<const float*> ws;
  std::vector<const int8_t*> qs;
  std::vector<const float*> scales;
  std::vector<int> outs;
  for (const LinearW* l : ls) {
    ws.push_back(l->w);
    qs.push_back(l->q);
    scales.push_back(l->scale);
    outs.push_back(l->out);
  }
  const int in = (*ls.begin())->in;
  if ((*ls.begin())->q != nullptr) return PackedWeight::PackInt8Stacked(qs, scales, outs, in);
  return PackedWeight::PackStacked(ws, outs, in);
}

void Pack(LinearW* l) { l->p = PackStack({l}); }

std::vector<float> Concat(std::initializer_list<const LinearW*> ls) {
  std::vector<float> out;
  for (const LinearW* l : ls) out.insert(out.end(), l->b, l->b + l->out);
  return out;
}

// packs every weight the step multiplies, stacking those that read the same rows
void PackAll(Weights* w) {
  for (EncoderLayerW& e : w->layers) {
    for (LinearW* l : {&e.q, &e.o, &e.inter, &e.out}) Pack(l);
    e.kv = PackStack({&e.k, &e.v});
    e.kv_bias = Concat({&e.k, &e.v});
  }
  for (LinearW* l : {&w->img_projection, &w->img_embedding, &w->action_proj}) Pack(l);
  if (w->tag_classifier.w != nullptr) {
    for (LinearW* l : {&w->tag_classifier, &w->tag_embedding}) Pack(l);
  }
  for (DecoderLayerW& d : w->decoder) {
    for (LinearW* l : {&d.q, &d.kv, &d.o, &d.ff1, &d.ff2}) Pack(l);
  }
  for (LinearW* l : {&w->actor.l1, &w->next_instruction.l1, &w->object.l1}) Pack(l);
  w->decoder_heads = PackStack({&w->actor.l0, &w->next_instruction.l0, &w->condition});
  w->decoder_heads_bias = Concat({&w->actor.l0, &w->next_instruction.l0, &w->condition});
  if (w->has_receptacle) {
    Pack(&w->receptacle.l1);
    w->object_heads = PackStack({&w->object.l0, &w->receptacle.l0});
    w->object_heads_bias = Concat({&w->object.l0, &w->receptacle.l0});
  } else {
    w->object_heads = PackStack({&w->object.l0});
    w->object_heads_bias = Concat({&w->object.l0});
  }
  if (w->has_target_actor) {
    for (LinearW* l : {&w->target_actor.l0, &w->target_actor.l1}) Pack(l);
  }
}

// the BERT embeddings and encoder layers
void BindEncoder(Binder& b, const ModelConfig& c, Weights& w) {
  const int h = c.hidden_size;
  const std::string bert = "embert.bert.";
  w.word_emb = b.Get(bert + "embeddings.word_embeddings.weight", {c.vocab_size, h});
  w.pos_emb = b.Get(bert + "embeddings.position_embeddings.weight", {c.max_position_embeddings, h});
  w.type_emb = b.Get(bert + "embeddings.token_type_embeddings.weight", {c.type_vocab_size, h});
  w.emb_ln = b.Norm(bert + "embeddings.LayerNorm", h);
  for (int l = 0; l < c.num_hidden_layers; ++l) {
    const std::string p = absl::StrCat(bert, "encoder.layer.", l, ".");
    EncoderLayerW e;
    e.q = b.Lin(p + "attention.self.query", h, h, kBias, kInt8Able);
    e.k = b.Lin(p + "attention.self.key", h, h, kBias, kInt8Able);
    e.v = b.Lin(p + "attention.self.value", h, h, kBias, kInt8Able);
    e.o = b.Lin(p + "attention.output.dense", h, h, kBias, kInt8Able);
    e.attn_ln = b.Norm(p + "attention.output.LayerNorm", h);
    e.inter = b.Lin(p + "intermediate.dense", c.intermediate_size, h, kBias, kInt8Able);
    e.out = b.Lin(p + "output.dense", h, c.intermediate_size, kBias, kInt8Able);
    e.out_ln = b.Norm(p + "output.LayerNorm", h);
    w.layers.push_back(e);
  }
}

// the object embedding, the object tags and the training-only region classifier
void BindObjects(Binder& b, const ModelConfig& c, Weights& w) {
  const int h = c.hidden_size;
  const std::string bert = "embert.bert.";
  // the object embedding stays fp32: its input is perception features beside unit-scale angles
  // and box terms, and one row scale set by the largest feature leaves the geometry a few codes
  // (docs/model.md)
  w.img_projection = b.Lin(bert + "img_projection", c.img_projection_dim, c.object_feature_dim());
  w.img_embedding = b.Lin(bert + "img_embedding", h, c.img_projection_dim, kBias);
  if (c.object_tags > 0) {
    w.tag_classifier = b.Lin(bert + "tag_classifier", c.object_tags, c.object_feature_dim());
    w.tag_embedding = b.Lin(bert + "tag_embedding", h, c.object_tags, kNoBias);
  }
  if (c.num_object_classes > 0) {
    // training-only head: validated, not used at inference
    b.Lin("embert.visual_cls.transform.dense", h, h);
    b.Norm("embert.visual_cls.transform.LayerNorm", h);
    b.Lin("embert.visual_cls.decoder", c.num_object_classes, h);
  }
}

// the previous action's embedding and the state decoder's layers
void BindDecoder(Binder& b, const ModelConfig& c, Weights& w) {
  const int h = c.hidden_size;
  const int hd = c.decoder_heads * c.decoder_head_dim;
  w.action_table =
      b.Get("state_encoder.word_emb.emb_layers.0.weight", {c.num_actions() + 2, c.action_embedding_dim});
  w.action_proj = b.Lin("state_encoder.word_emb.emb_layers.1", h, c.action_embedding_dim, kNoBias);
  for (int l = 0; l < c.decoder_layers; ++l) {
    const std::string p = absl::StrCat("state_encoder.layers.", l, ".");
    DecoderLayerW d;
    // the decoder stays fp32: one row a session a step, so int8 saves little time, and its
    // weights' rounding moved the logits most for their cost (docs/model.md); r_net only
    // feeds the relative-position table computed here at load
    d.q = b.Lin(p + "dec_attn.q_net", hd, h, kNoBias);
    d.kv = b.Lin(p + "dec_attn.kv_net", 2 * hd, h, kNoBias);
    d.o = b.Lin(p + "dec_attn.o_net", h, hd, kNoBias);
    d.r = b.Lin(p + "dec_attn.r_net", hd, h, kNoBias);
    d.r_w_bias = b.Get(p + "dec_attn.r_w_bias", {c.decoder_heads, c.decoder_head_dim});
    d.r_r_bias = b.Get(p + "dec_attn.r_r_bias", {c.decoder_heads, c.decoder_head_dim});
    d.attn_ln = b.Norm(p + "dec_attn.layer_norm", h);
    d.ff1 = b.Lin(p + "pos_ff.CoreNet.0", c.decoder_inner_size, h);
    d.ff2 = b.Lin(p + "pos_ff.CoreNet.3", h, c.decoder_inner_size);
    d.ff_ln = b.Norm(p + "pos_ff.layer_norm", h);
    w.decoder.push_back(std::move(d));
  }
}

// the heads: the heads on the decoder's row (one a session) stay fp32, as the decoder; those
// on the object rows run their hidden layer int8
void BindHeads(Binder& b, const ModelConfig& c, Weights& w) {
  const int h = c.hidden_size;
  w.condition = b.Lin("condition_hidden", h, h);
  w.actor = b.Head("actor", h, c.num_actions(), !kInt8Able);
  w.next_instruction = b.Head("start_instr_predictor", h, 1, !kInt8Able);
  w.object = b.Head("obj_scorer", h, 1, kInt8Able);
  w.has_receptacle = c.has_receptacle_scorer;
  if (w.has_receptacle) w.receptacle = b.Head("nav_receptacle_scorer", h, 1, kInt8Able);
  w.has_target_actor = c.actor_reads_target;
  if (w.has_target_actor) w.target_actor = b.Head("target_actor", h, c.num_actions(), !kInt8Able);
}

}  // namespace

absl::StatusOr<Weights> BindWeights(const SafetensorsFile& file, const ModelConfig& c, int cls_id,
                                    WeightMode mode) {
  Weights w;
  w.mode = mode;
  Binder b(file, &w);
  BindEncoder(b, c, w);
  BindObjects(b, c, w);
  BindDecoder(b, c, w);
  BindHeads(b, c, w);
  if (absl::Status st = b.Finish(); !st.ok()) return st;

  // derived constants
  for (DecoderLayerW& d : w.decoder) RelativePositions(c, &d);
  PackAll(&w);
  const int h = c.hidden_size;
  w.cls_embedding.resize(static_cast<size_t>(h));
  for (int i = 0; i < h; ++i) {
    w.cls_embedding[i] = (w.word_emb[static_cast<size_t>(cls_id) * h + i] + w.pos_emb[i]) + w.type_emb[i];
  }
  AddLayerNorm(1, h, w.cls_embedding.data(), h, nullptr, 0, w.emb_ln.g, w.emb_ln.b, c.layer_norm_eps);
  return w;
}

}  // namespace embert::model
