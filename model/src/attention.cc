#include "attention.h"

#include <cstring>

#include "ops.h"

namespace embert::model {

void AttendHead(int rows, int head_dim, float scale, const float* q, int ldq, const KeyBlock& a,
                const KeyBlock& b, int ldkv, float* scores, int lds, float* ctx, int ldctx, GemmScratch* s) {
  const int n = a.n + b.n;
  for (int r = 0; r < rows; ++r) std::memset(scores + static_cast<size_t>(r) * lds, 0, sizeof(float) * n);
  // [rows, dh] x [n, dh]^T -> [rows, n]
  GemmNT(rows, a.n, head_dim, q, ldq, a.k, ldkv, scores, lds, scale, s);
  if (b.n > 0) GemmNT(rows, b.n, head_dim, q, ldq, b.k, ldkv, scores + a.n, lds, scale, s);
  for (const KeyBlock* blk : {&a, &b}) {
    if (blk->mask_add == nullptr) continue;
    const int off = blk == &a ? 0 : a.n;
    for (int r = 0; r < rows; ++r) {
      float* sr = scores + static_cast<size_t>(r) * lds + off;
      for (int j = 0; j < blk->n; ++j) sr[j] += blk->mask_add[j];
    }
  }
  SoftmaxRows(rows, n, scores, lds);
  for (int r = 0; r < rows; ++r)
    std::memset(ctx + static_cast<size_t>(r) * ldctx, 0, sizeof(float) * head_dim);
  // [rows, n] x [n, dh] -> [rows, dh]
  GemmNN(rows, head_dim, a.n, scores, lds, a.v, ldkv, ctx, ldctx, 1.0f, s);
  if (b.n > 0) GemmNN(rows, head_dim, b.n, scores + a.n, lds, b.v, ldkv, ctx, ldctx, 1.0f, s);
}

}  // namespace embert::model
