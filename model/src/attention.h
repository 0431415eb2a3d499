// One attention head over up to two blocks of keys/values (used by the
// language and visual passes of the encoder).
#ifndef EMBERT_MODEL_SRC_ATTENTION_H_
#define EMBERT_MODEL_SRC_ATTENTION_H_

#include "gemm.h"

namespace embert::model {

struct KeyBlock {
  const float* k = nullptr;  // [n, head_dim] with leading dimension ld
  const float* v = nullptr;
  int n = 0;
  const float* mask_add = nullptr;  // [n] additive, or null
};

// ctx[rows, head_dim] = softmax(q k^T * scale + mask) v over the keys of a then b.
// scores: [rows, lds] scratch with lds >= a.n + b.n.
void AttendHead(int rows, int head_dim, float scale, const float* q, int ldq, const KeyBlock& a,
                const KeyBlock& b, int ldkv, float* scores, int lds, float* ctx, int ldctx, GemmScratch* s);

}  // namespace embert::model

#endif  // EMBERT_MODEL_SRC_ATTENTION_H_
