// The segment-level recurrent action decoder (TransformerXL-style, DESIGN §3)
// and the heads. Memory keys/values are cached per session in a ring, and the
// relative-position projections are fixed per model, so a step costs
// O(mem_len * heads * head_dim) per layer plus the small projections.
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "model_impl.h"
#include "ops.h"

namespace embert::model {
namespace {

// the final visual-pass row of session s's compact detection d (its CLS row comes first)
const float* DetectionRow(const Workspace& ws, int s, int d, int h) {
  const int d0 = ws.det_offset[static_cast<size_t>(s)];
  return ws.x.data() + static_cast<size_t>(ws.vis_offset[static_cast<size_t>(s)] + 1 + d - d0) * h;
}

// h_t = H[CLS] * H[last SEP] of each session, and the decoder's input: its previous action's
// embedding, projected and scaled by sqrt(h)
void DecoderInput(const ModelConfig& c, const Weights& w, std::span<Session::State* const> states,
                  Workspace& ws) {
  const int b = static_cast<int>(states.size());
  const int h = c.hidden_size;
  const int de = c.action_embedding_dim;
  const float emb_scale = static_cast<float>(std::sqrt(static_cast<double>(h)));
  for (int s = 0; s < b; ++s) {
    const Session::State& st = *states[static_cast<size_t>(s)];
    const float* cls = ws.x.data() + static_cast<size_t>(ws.vis_offset[static_cast<size_t>(s)]) * h;
    float* ht = ws.h_t.data() + static_cast<size_t>(s) * h;
    for (int i = 0; i < h; ++i) ht[i] = cls[i] * st.sep_state[static_cast<size_t>(i)];
    std::memcpy(ws.dec_tmp.data() + static_cast<size_t>(s) * de,
                w.action_table + static_cast<size_t>(st.prev_action) * de,
                sizeof(float) * static_cast<size_t>(de));
  }
  // [B, d_embed] x [h, d_embed]^T -> [B, h]
  Linear(b, ws.dec_tmp.data(), de, w.action_proj.p, nullptr, ws.dec_x.data(), h, &ws.gemm);
  for (int i = 0; i < b * h; ++i) ws.dec_x[static_cast<size_t>(i)] *= emb_scale;
}

// layer l's key/value of each session's h_t into its oldest memory slot, the slot's old
// entry kept in ws.mem_undo (UndoDecoderStep)
void StoreMemory(const ModelConfig& c, const DecoderLayerW& d, int l, std::span<Session::State* const> states,
                 Workspace& ws) {
  const int b = static_cast<int>(states.size());
  const int hd = c.decoder_heads * c.decoder_head_dim;
  const int m = c.decoder_mem_len;
  // [B, h] x [2hd, h]^T -> [B, 2hd]
  Linear(b, ws.h_t.data(), c.hidden_size, d.kv.p, nullptr, ws.dec_kv.data(), 2 * hd, &ws.gemm);
  for (int s = 0; s < b; ++s) {
    Session::State& st = *states[static_cast<size_t>(s)];
    float* layer = st.mem_kv.data() + static_cast<size_t>(l) * 2 * m * hd;
    const float* kv = ws.dec_kv.data() + static_cast<size_t>(s) * 2 * hd;
    float* key = layer + static_cast<size_t>(st.mem_head) * hd;
    float* value = layer + static_cast<size_t>(m + st.mem_head) * hd;
    float* undo = ws.mem_undo.data() + (static_cast<size_t>(s) * c.decoder_layers + l) * 2 * hd;
    std::memcpy(undo, key, sizeof(float) * static_cast<size_t>(hd));
    std::memcpy(undo + hd, value, sizeof(float) * static_cast<size_t>(hd));
    std::memcpy(key, kv, sizeof(float) * static_cast<size_t>(hd));
    std::memcpy(value, kv + hd, sizeof(float) * static_cast<size_t>(hd));
  }
}

// head n of layer l for batch session s: attention of its query (ws.dec_q) over the memory
// slots, content and relative-position terms, into its columns of ws.dec_vec
void AttendHead(const ModelConfig& c, const DecoderLayerW& d, int l, const Session::State& st, int s, int n,
                Workspace& ws) {
  const int dh = c.decoder_head_dim;
  const int hd = c.decoder_heads * dh;
  const int m = c.decoder_mem_len;
  const float scale = static_cast<float>(1.0 / std::sqrt(static_cast<double>(dh)));
  const float* keys = st.mem_kv.data() + static_cast<size_t>(l) * 2 * m * hd + static_cast<size_t>(n) * dh;
  const float* vals = keys + static_cast<size_t>(m) * hd;
  const float* rel = d.rel.data() + static_cast<size_t>(n) * dh;
  const float* q = ws.dec_q.data() + static_cast<size_t>(s) * hd + static_cast<size_t>(n) * dh;
  float* score = ws.dec_scores.data();
  float* bd = score + m;
  float qw[1024], qr[1024];
  for (int i = 0; i < dh; ++i) {
    qw[i] = q[i] + d.r_w_bias[n * dh + i];
    qr[i] = q[i] + d.r_r_bias[n * dh + i];
  }
  // content term per slot, position term per distance
  for (int j = 0; j < m; ++j) {
    float ac = 0, pos = 0;
    const float* kj = keys + static_cast<size_t>(j) * hd;
    const float* rj = rel + static_cast<size_t>(j) * hd;
    for (int i = 0; i < dh; ++i) {
      ac += qw[i] * kj[i];
      pos += qr[i] * rj[i];
    }
    score[j] = ac;
    bd[j] = pos;
  }
  // slots at distance >= visible are the initial zeros (masked when configured)
  const int visible = c.decoder_mask_empty_memory ? std::min(st.mem_filled + 1, m) : m;
  for (int j = 0; j < m; ++j) {
    const int dist = (st.mem_head - j + m) % m;
    score[j] = dist < visible ? (score[j] + bd[dist]) * scale : -INFINITY;
  }
  SoftmaxRows(1, m, score, m);
  float* vec = ws.dec_vec.data() + static_cast<size_t>(s) * hd + static_cast<size_t>(n) * dh;
  std::fill(vec, vec + dh, 0.0f);
  for (int j = 0; j < m; ++j) {
    const float p = score[j];
    const float* vj = vals + static_cast<size_t>(j) * hd;
    for (int i = 0; i < dh; ++i) vec[i] += p * vj[i];
  }
}

// the attention output and the feed-forward block of one layer on ws.dec_x, post-LN residuals
void OutputAndFeedForward(const ModelConfig& c, const DecoderLayerW& d, int b, Workspace& ws) {
  const int h = c.hidden_size;
  const int hd = c.decoder_heads * c.decoder_head_dim;
  // [B, hd] x [h, hd]^T -> [B, h]
  Linear(b, ws.dec_vec.data(), hd, d.o.p, nullptr, ws.dec_tmp.data(), h, &ws.gemm);
  AddLayerNorm(b, h, ws.dec_x.data(), h, ws.dec_tmp.data(), h, d.attn_ln.g, d.attn_ln.b,
               c.decoder_layer_norm_eps);
  Linear(b, ws.dec_x.data(), h, d.ff1.p, d.ff1.b, ws.dec_inner.data(), c.decoder_inner_size, &ws.gemm);
  ReluInPlace(b, c.decoder_inner_size, ws.dec_inner.data(), c.decoder_inner_size);
  Linear(b, ws.dec_inner.data(), c.decoder_inner_size, d.ff2.p, d.ff2.b, ws.dec_tmp.data(), h, &ws.gemm);
  AddLayerNorm(b, h, ws.dec_x.data(), h, ws.dec_tmp.data(), h, d.ff_ln.g, d.ff_ln.b,
               c.decoder_layer_norm_eps);
}

}  // namespace

void Model::Impl::DecoderStep(std::span<Session::State* const> states, Workspace& ws) const {
  const ModelConfig& c = config;
  const int b = static_cast<int>(states.size());
  const int nh = c.decoder_heads;
  const int m = c.decoder_mem_len;
  DecoderInput(c, w, states, ws);
  for (int l = 0; l < c.decoder_layers; ++l) {
    const DecoderLayerW& d = w.decoder[static_cast<size_t>(l)];
    StoreMemory(c, d, l, states, ws);
    // [B, h] x [hd, h]^T -> [B, hd]
    Linear(b, ws.dec_x.data(), c.hidden_size, d.q.p, nullptr, ws.dec_q.data(), nh * c.decoder_head_dim,
           &ws.gemm);
    for (int job = 0; job < b * nh; ++job) {
      AttendHead(c, d, l, *states[static_cast<size_t>(job / nh)], job / nh, job % nh, ws);
    }
    OutputAndFeedForward(c, d, b, ws);
  }
  for (int s = 0; s < b; ++s) {
    Session::State& st = *states[static_cast<size_t>(s)];
    ws.mem_filled_undo[static_cast<size_t>(s)] = st.mem_filled;
    st.mem_head = (st.mem_head + 1) % m;
    st.mem_filled = std::min(st.mem_filled + 1, m);
  }
}

bool Model::Impl::NewMemoryIsFinite(const Session::State& st) const {
  const ModelConfig& c = config;
  const int m = c.decoder_mem_len;
  const size_t hd = static_cast<size_t>(c.decoder_heads) * static_cast<size_t>(c.decoder_head_dim);
  const size_t slot = static_cast<size_t>((st.mem_head - 1 + m) % m);  // the slot DecoderStep wrote
  for (int l = 0; l < c.decoder_layers; ++l) {
    for (size_t kv = 0; kv < 2; ++kv) {
      const float* e = st.mem_kv.data() + (static_cast<size_t>(l) * 2 + kv) * m * hd + slot * hd;
      for (size_t i = 0; i < hd; ++i) {
        if (!std::isfinite(e[i])) return false;
      }
    }
  }
  return true;
}

void Model::Impl::UndoDecoderStep(Session::State& st, int s, const Workspace& ws) const {
  const ModelConfig& c = config;
  const int m = c.decoder_mem_len;
  const size_t hd = static_cast<size_t>(c.decoder_heads) * static_cast<size_t>(c.decoder_head_dim);
  st.mem_head = (st.mem_head - 1 + m) % m;
  st.mem_filled = ws.mem_filled_undo[static_cast<size_t>(s)];
  for (int l = 0; l < c.decoder_layers; ++l) {
    const float* undo = ws.mem_undo.data() + (static_cast<size_t>(s) * c.decoder_layers + l) * 2 * hd;
    float* layer = st.mem_kv.data() + static_cast<size_t>(l) * 2 * m * hd;
    std::memcpy(layer + static_cast<size_t>(st.mem_head) * hd, undo, sizeof(float) * hd);
    std::memcpy(layer + static_cast<size_t>(m + st.mem_head) * hd, undo + hd, sizeof(float) * hd);
  }
}

void Model::Impl::Heads(int b, Workspace& ws) const {
  const ModelConfig& c = config;
  const int h = c.hidden_size;
  // [B, h] -> [B, 3h]: actor hidden | next-instruction hidden | conditional scale
  Linear(b, ws.dec_x.data(), h, w.decoder_heads, w.decoder_heads_bias.data(), ws.head_tmp.data(), 3 * h,
         &ws.gemm);
  GeluInPlace(b, 2 * h, ws.head_tmp.data(), 3 * h);
  Linear(b, ws.head_tmp.data(), 3 * h, w.actor.l1.p, w.actor.l1.b, ws.action_logits.data(), c.num_actions(),
         &ws.gemm);
  Linear(b, ws.head_tmp.data() + h, 3 * h, w.next_instruction.l1.p, w.next_instruction.l1.b,
         ws.next_logit.data(), 1, &ws.gemm);
  // stateful object rows of the D real detections: c * H_obj
  for (int s = 0; s < b; ++s) {
    const float* cs = ws.head_tmp.data() + static_cast<size_t>(s) * 3 * h + 2 * h;
    const int d0 = ws.det_offset[static_cast<size_t>(s)], d1 = ws.det_offset[static_cast<size_t>(s) + 1];
    for (int d = d0; d < d1; ++d) {
      const float* hrow = DetectionRow(ws, s, d, h);
      float* out = ws.stateful.data() + static_cast<size_t>(d) * h;
      for (int j = 0; j < h; ++j) out[j] = cs[j] * hrow[j];
    }
  }
  // [D, h] -> [D, 2h] (object | receptacle hidden) -> one logit each
  const int rows = ws.det_offset[static_cast<size_t>(b)];
  const int wide = w.object_heads.out();
  Linear(rows, ws.stateful.data(), h, w.object_heads, w.object_heads_bias.data(), ws.obj_hidden.data(), wide,
         &ws.gemm);
  GeluInPlace(rows, wide, ws.obj_hidden.data(), wide);
  Linear(rows, ws.obj_hidden.data(), wide, w.object.l1.p, w.object.l1.b, ws.obj_logits.data(), 1, &ws.gemm);
  if (w.has_receptacle) {
    Linear(rows, ws.obj_hidden.data() + h, wide, w.receptacle.l1.p, w.receptacle.l1.b, ws.recep_logits.data(),
           1, &ws.gemm);
  }
  if (w.has_target_actor) TargetActor(b, ws);
}

void Model::Impl::TargetActor(int b, Workspace& ws) const {
  const ModelConfig& c = config;
  const int h = c.hidden_size;
  const int na = c.num_actions();
  // the object scorer's choice as a soft pointer: t = sum_d softmax(obj logits)_d * H_obj_d
  // over the session's real detections (t = 0 with none)
  float* p = ws.target_prob.data();
  for (int s = 0; s < b; ++s) {
    float* t = ws.target_row.data() + static_cast<size_t>(s) * h;
    std::fill(t, t + h, 0.0f);
    const int d0 = ws.det_offset[static_cast<size_t>(s)], d1 = ws.det_offset[static_cast<size_t>(s) + 1];
    if (d1 == d0) continue;
    std::copy(ws.obj_logits.data() + d0, ws.obj_logits.data() + d1, p);
    SoftmaxRows(1, d1 - d0, p, d1 - d0);
    for (int d = d0; d < d1; ++d) {
      const float* hrow = DetectionRow(ws, s, d, h);
      const float pd = p[static_cast<size_t>(d - d0)];
      for (int j = 0; j < h; ++j) t[j] += pd * hrow[j];
    }
  }
  // action_logits += target_actor(t): Linear(h, h) -> GELU -> Linear(h, A)
  const HeadW& ta = w.target_actor;
  Linear(b, ws.target_row.data(), h, ta.l0.p, ta.l0.b, ws.target_hidden.data(), h, &ws.gemm);
  GeluInPlace(b, h, ws.target_hidden.data(), h);
  Linear(b, ws.target_hidden.data(), h, ta.l1.p, ta.l1.b, ws.target_logits.data(), na, &ws.gemm);
  for (int i = 0; i < b * na; ++i) {
    ws.action_logits[static_cast<size_t>(i)] += ws.target_logits[static_cast<size_t>(i)];
  }
}

}  // namespace embert::model
