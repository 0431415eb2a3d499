// The two-pass encoder (DESIGN §3): the language pass once per instruction,
// the visual pass over [CLS; objects] every step.
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "attention.h"
#include "model_impl.h"
#include "ops.h"

namespace embert::model {
namespace {

void Resize(std::vector<float>& v, size_t n) {
  if (v.size() < n) v.resize(n);
}

// runs body(job, thread) for job in [0, jobs) on the model threads
template <typename F>
void ParallelJobs(int jobs, F&& body) {
  const int threads = std::min(ModelThreads(), jobs);
  if (threads <= 1) {
    for (int j = 0; j < jobs; ++j) body(j, 0);
    return;
  }
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int j = 0; j < jobs; ++j) body(j, omp_get_thread_num());
}

// x = LN(x + FFN(x)) and x = LN(x + O ctx): the rest of a BERT layer after attention
void FinishLayer(const EncoderLayerW& e, const ModelConfig& c, int rows, float* x, float* ctx, float* tmp,
                 float* inter, GemmContext* g) {
  const int h = c.hidden_size;
  // [rows, h] x [h, h]^T -> [rows, h]
  Linear(rows, ctx, h, e.o.p, e.o.b, tmp, h, g);
  AddLayerNorm(rows, h, x, h, tmp, h, e.attn_ln.g, e.attn_ln.b, c.layer_norm_eps);
  // [rows, h] -> [rows, inter] -> [rows, h]
  Linear(rows, x, h, e.inter.p, e.inter.b, inter, c.intermediate_size, g);
  GeluInPlace(rows, c.intermediate_size, inter, c.intermediate_size);
  Linear(rows, inter, c.intermediate_size, e.out.p, e.out.b, tmp, h, g);
  AddLayerNorm(rows, h, x, h, tmp, h, e.out_ln.g, e.out_ln.b, c.layer_norm_eps);
}

}  // namespace

void Workspace::Ensure(const ModelConfig& c, const PackedWeight* largest, const PackedWeight* largest_int8,
                       int want_sessions) {
  const int threads = ModelThreads();
  gemm.EnsureThreads(threads);
  const size_t h = static_cast<size_t>(c.hidden_size);
  const size_t r = static_cast<size_t>(VisualRows(c));
  const size_t n = static_cast<size_t>(c.total_objects());
  const size_t max_text = static_cast<size_t>(c.max_text_length);
  const size_t hd = static_cast<size_t>(c.decoder_heads * c.decoder_head_dim);
  const size_t th = static_cast<size_t>(threads);
  const size_t b = static_cast<size_t>(std::max(want_sessions, sessions));
  const size_t vr = b * r;
  const size_t tt = b * (max_text - 1);
  Resize(x, (vr + tt) * h);
  Resize(k, (vr + tt) * 2 * h);
  Resize(q, vr * h);
  Resize(ctx, vr * h);
  Resize(tmp, vr * h);
  Resize(inter, vr * static_cast<size_t>(c.intermediate_size));
  Resize(feats, b * n * static_cast<size_t>(c.object_feature_dim()));
  Resize(proj, b * n * static_cast<size_t>(c.img_projection_dim));
  if (c.object_tags > 0) {
    Resize(tag_probs, b * n * static_cast<size_t>(c.object_tags));
    Resize(tag_rows, b * n * h);
  }
  Resize(scores, th * r * (r + max_text));
  Resize(dec_x, b * h);
  Resize(dec_q, b * hd);
  Resize(dec_kv, b * 2 * hd);
  Resize(dec_vec, b * hd);
  Resize(dec_tmp, b * std::max<size_t>(h, static_cast<size_t>(c.action_embedding_dim)));
  Resize(dec_inner, b * static_cast<size_t>(c.decoder_inner_size));
  Resize(dec_scores, th * 2 * static_cast<size_t>(c.decoder_mem_len));
  Resize(h_t, b * h);
  Resize(mem_undo, b * static_cast<size_t>(c.decoder_layers) * 2 * hd);
  if (mem_filled_undo.size() < b) mem_filled_undo.resize(b);
  Resize(head_tmp, b * 3 * h);
  Resize(stateful, b * n * h);
  Resize(obj_hidden, b * n * 2 * h);
  Resize(action_logits, b * static_cast<size_t>(c.num_actions()));
  Resize(next_logit, b);
  Resize(obj_logits, b * n);
  Resize(recep_logits, b * n);
  Resize(target_prob, n);
  Resize(target_row, b * h);
  Resize(target_hidden, b * h);
  Resize(target_logits, b * static_cast<size_t>(c.num_actions()));
  for (std::vector<int>* v : {&text_offset, &vis_offset, &det_offset}) {
    if (v->size() < b + 1) v->resize(b + 1);
  }
  if (det_slot.size() < b * n) det_slot.resize(b * n);
  Resize(lx, max_text * h);
  Resize(lq, max_text * h);
  Resize(lk, max_text * 2 * h);
  Resize(lctx, max_text * h);
  Resize(ltmp, max_text * h);
  Resize(linter, max_text * static_cast<size_t>(c.intermediate_size));
  Resize(lscores, th * max_text * max_text);
  if (static_cast<int>(b) > sessions || threads > reserved_threads) {
    // packing buffers for the largest products, on every thread
    const int keys = static_cast<int>(r + max_text);
    const int dh = c.hidden_size / c.num_attention_heads;
    for (GemmScratch& g : gemm.threads) {
      ReserveGemm(keys, keys, dh, &g);
      ReserveGemm(keys, dh, keys, &g);
    }
    for (const PackedWeight* p : {largest, largest_int8}) {
      if (p != nullptr) ReserveLinear(static_cast<int>(vr + tt), *p, &gemm);
    }
    reserved_threads = threads;
  }
  sessions = static_cast<int>(b);
  text_rows = static_cast<int>(tt);
}

void Model::Impl::LanguagePass(Session::State& s, Workspace& ws) const {
  const ModelConfig& c = config;
  const EncodedPair& p = s.tokens[static_cast<size_t>(s.instruction)];
  const int len = static_cast<int>(p.ids.size());
  const int h = c.hidden_size;
  const int heads = c.num_attention_heads;
  const int dh = h / heads;
  const float scale = 1.0f / std::sqrt(static_cast<float>(dh));
  // embeddings: [L, h]
  for (int i = 0; i < len; ++i) {
    float* xr = ws.lx.data() + static_cast<size_t>(i) * h;
    const float* we = w.word_emb + static_cast<size_t>(p.ids[i]) * h;
    const float* pe = w.pos_emb + static_cast<size_t>(i) * h;
    const float* te = w.type_emb + static_cast<size_t>(p.type_ids[i]) * h;
    for (int j = 0; j < h; ++j) xr[j] = (we[j] + pe[j]) + te[j];
  }
  AddLayerNorm(len, h, ws.lx.data(), h, nullptr, 0, w.emb_ln.g, w.emb_ln.b, c.layer_norm_eps);

  s.text_rows = len - 1;
  s.text_inputs.resize(static_cast<size_t>(c.num_hidden_layers) * (len - 1) * h);
  for (int l = 0; l < c.num_hidden_layers; ++l) {
    const EncoderLayerW& e = w.layers[static_cast<size_t>(l)];
    // keep this layer's text-row inputs for the visual pass
    std::memcpy(s.text_inputs.data() + static_cast<size_t>(l) * (len - 1) * h, ws.lx.data() + h,
                sizeof(float) * static_cast<size_t>(len - 1) * h);
    // [L, h] x [h, h]^T -> [L, h] for q; [L, h] x [2h, h]^T -> [L, 2h] for k | v
    Linear(len, ws.lx.data(), h, e.q.p, e.q.b, ws.lq.data(), h, &ws.gemm);
    Linear(len, ws.lx.data(), h, e.kv, e.kv_bias.data(), ws.lk.data(), 2 * h, &ws.gemm);
    const int lds = c.max_text_length;
    ParallelJobs(heads, [&](int head, int t) {
      const size_t off = static_cast<size_t>(head) * dh;
      KeyBlock a{ws.lk.data() + off, ws.lk.data() + h + off, len, nullptr};
      AttendHead(len, dh, scale, ws.lq.data() + off, h, a, KeyBlock{}, 2 * h,
                 ws.lscores.data() + static_cast<size_t>(t) * lds * lds, lds, ws.lctx.data() + off, h,
                 &ws.gemm.threads[static_cast<size_t>(t)]);
    });
    FinishLayer(e, c, len, ws.lx.data(), ws.lctx.data(), ws.ltmp.data(), ws.linter.data(), &ws.gemm);
  }
  s.sep_state.assign(ws.lx.data() + static_cast<size_t>(len - 1) * h,
                     ws.lx.data() + static_cast<size_t>(len) * h);
  s.cache_instruction = s.instruction;
}

void Model::Impl::ObjectInput(std::span<const StepInput> inputs, Workspace& ws) const {
  const ModelConfig& c = config;
  const int df = c.object_feature_dim();
  const int dv = c.visual_feature_dim;
  const int h = c.hidden_size;
  const double width = c.image_width, height = c.image_height;
  const int b = static_cast<int>(inputs.size());
  // only real detections become rows: an empty slot's key is masked to an exact zero weight and
  // its own outputs are discarded, so leaving it out changes nothing
  int d_total = 0;
  for (int s = 0; s < b; ++s) {
    const StepInput& in = inputs[static_cast<size_t>(s)];
    ws.det_offset[static_cast<size_t>(s)] = d_total;
    ws.vis_offset[static_cast<size_t>(s)] = d_total + s;
    const double agent_yaw_deg =
        c.object_heading == ObjectHeading::kWorld ? static_cast<double>(in.agent_yaw_deg) : 0.0;
    int slot = 0;
    for (int view = 0; view < kNumViews; ++view) {
      const auto& dets = in.views[static_cast<size_t>(view)].detections;
      for (size_t i = 0; i < dets.size(); ++i, ++d_total) {
        const DetectionInput& d = dets[i];
        ws.det_slot[static_cast<size_t>(d_total)] = slot + static_cast<int>(i);
        float* f = ws.feats.data() + static_cast<size_t>(d_total) * df;
        std::memcpy(f, d.features, sizeof(float) * static_cast<size_t>(dv));
        const double cx = (static_cast<double>(d.x1) + d.x2) / 2.0;
        const double cy = (static_cast<double>(d.y1) + d.y2) / 2.0;
        constexpr double kDeg = M_PI / 180.0;
        const double yaw = (agent_yaw_deg + kViewYawOffsetDeg[static_cast<size_t>(view)]) * kDeg +
                           std::atan((cx / width - 0.5) * 2.0);
        const double pitch =
            -static_cast<double>(in.camera_horizon_deg) * kDeg + std::atan((0.5 - cy / height) * 2.0);
        f[dv + 0] = static_cast<float>(std::sin(yaw));
        f[dv + 1] = static_cast<float>(std::cos(yaw));
        f[dv + 2] = static_cast<float>(std::sin(pitch));
        double box[5] = {
            d.x1 / width, d.y1 / height, d.x2 / width, d.y2 / height,
            (static_cast<double>(d.x2) - d.x1) * (static_cast<double>(d.y2) - d.y1) / (width * height)};
        double norm = 0;
        for (double& v : box) {
          v -= 0.5;
          norm += v * v;
        }
        norm = std::max(std::sqrt(norm), 1e-12);
        for (int j = 0; j < 5; ++j) f[dv + 3 + j] = static_cast<float>(box[j] / norm);
      }
      slot += c.objects_per_view[static_cast<size_t>(view)];
    }
  }
  ws.det_offset[static_cast<size_t>(b)] = d_total;
  ws.vis_offset[static_cast<size_t>(b)] = d_total + b;
  // [D, d_f] -> [D, proj] -> [D, h] over the D real detections of all sessions
  Linear(d_total, ws.feats.data(), df, w.img_projection.p, w.img_projection.b, ws.proj.data(),
         c.img_projection_dim, &ws.gemm);
  Linear(d_total, ws.proj.data(), c.img_projection_dim, w.img_embedding.p, w.img_embedding.b, ws.tmp.data(),
         h, &ws.gemm);
  if (c.object_tags > 0 && d_total > 0) {
    // + tag_embedding(softmax(tag_classifier(features)))
    const int k = c.object_tags;
    Linear(d_total, ws.feats.data(), df, w.tag_classifier.p, w.tag_classifier.b, ws.tag_probs.data(), k,
           &ws.gemm);
    SoftmaxRows(d_total, k, ws.tag_probs.data(), k);
    Linear(d_total, ws.tag_probs.data(), k, w.tag_embedding.p, nullptr, ws.tag_rows.data(), h, &ws.gemm);
    const size_t all = static_cast<size_t>(d_total) * h;
    for (size_t i = 0; i < all; ++i) ws.tmp[i] += ws.tag_rows[i];
  }
  // rows of session s: [CLS; its detections] from vis_offset[s]
  for (int s = 0; s < b; ++s) {
    float* x = ws.x.data() + static_cast<size_t>(ws.vis_offset[static_cast<size_t>(s)]) * h;
    const int count = ws.det_offset[static_cast<size_t>(s) + 1] - ws.det_offset[static_cast<size_t>(s)];
    std::memcpy(x, w.cls_embedding.data(), sizeof(float) * static_cast<size_t>(h));
    std::memcpy(x + h, ws.tmp.data() + static_cast<size_t>(ws.det_offset[static_cast<size_t>(s)]) * h,
                sizeof(float) * static_cast<size_t>(count) * h);
  }
}

void Model::Impl::VisualPass(std::span<Session::State* const> states, Workspace& ws) const {
  const ModelConfig& c = config;
  const int b = static_cast<int>(states.size());
  const int h = c.hidden_size;
  const int vr = ws.vis_offset[static_cast<size_t>(b)];
  const int heads = c.num_attention_heads;
  const int dh = h / heads;
  const float scale = 1.0f / std::sqrt(static_cast<float>(dh));
  // text rows of all sessions follow the visual rows
  ws.text_offset[0] = 0;
  for (int s = 0; s < b; ++s)
    ws.text_offset[s + 1] = ws.text_offset[s] + states[static_cast<size_t>(s)]->text_rows;
  const int all = vr + ws.text_offset[b];
  const int lds = VisualRows(c) + c.max_text_length;
  for (int l = 0; l < c.num_hidden_layers; ++l) {
    const EncoderLayerW& e = w.layers[static_cast<size_t>(l)];
    for (int s = 0; s < b; ++s) {
      const Session::State& st = *states[static_cast<size_t>(s)];
      std::memcpy(ws.x.data() + static_cast<size_t>(vr + ws.text_offset[s]) * h,
                  st.text_inputs.data() + static_cast<size_t>(l) * st.text_rows * h,
                  sizeof(float) * static_cast<size_t>(st.text_rows) * h);
    }
    // queries from [CLS; objects] [vr, h]; keys | values also from the cached text rows [all, 2h]
    Linear(vr, ws.x.data(), h, e.q.p, e.q.b, ws.q.data(), h, &ws.gemm);
    Linear(all, ws.x.data(), h, e.kv, e.kv_bias.data(), ws.k.data(), 2 * h, &ws.gemm);
    ParallelJobs(b * heads, [&](int job, int t) {
      const int s = job / heads;
      const size_t off = static_cast<size_t>(job % heads) * dh;
      const int row0 = ws.vis_offset[static_cast<size_t>(s)];
      const int rows = ws.vis_offset[static_cast<size_t>(s) + 1] - row0;
      const size_t vis = static_cast<size_t>(row0) * h + off;
      const size_t kvis = static_cast<size_t>(row0) * 2 * h + off;
      const size_t ktxt = static_cast<size_t>(vr + ws.text_offset[s]) * 2 * h + off;
      KeyBlock a{ws.k.data() + kvis, ws.k.data() + kvis + h, rows, nullptr};
      KeyBlock tb{ws.k.data() + ktxt, ws.k.data() + ktxt + h, states[static_cast<size_t>(s)]->text_rows,
                  nullptr};
      AttendHead(rows, dh, scale, ws.q.data() + vis, h, a, tb, 2 * h,
                 ws.scores.data() + static_cast<size_t>(t) * VisualRows(c) * lds, lds, ws.ctx.data() + vis, h,
                 &ws.gemm.threads[static_cast<size_t>(t)]);
    });
    FinishLayer(e, c, vr, ws.x.data(), ws.ctx.data(), ws.tmp.data(), ws.inter.data(), &ws.gemm);
  }
}

}  // namespace embert::model
