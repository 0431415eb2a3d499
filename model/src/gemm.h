// Matrix products for the model: activations x activations on Eigen's GEBP kernels
// with caller-owned packing buffers (so that the step path never allocates once warmed
// up), activations x pre-packed weights (Linear) on the sgemm kernel, or on the int8
// kernel (qgemm.h) for a weight packed as int8.
// All matrices are row-major float with explicit leading dimensions.
#ifndef EMBERT_MODEL_SRC_GEMM_H_
#define EMBERT_MODEL_SRC_GEMM_H_

#include <cstddef>
#include <vector>

#include "qgemm.h"
#include "sgemm.h"

namespace embert::model {

// Packing buffers of one thread; grow on first use of a shape, then reused.
struct GemmScratch {
  std::vector<float> block_a;
  std::vector<float> block_b;
};

// Per-OpenMP-thread scratch for the threaded products.
struct GemmContext {
  std::vector<GemmScratch> threads;  // one per thread, sized by EnsureThreads
  std::vector<uint8_t> qx;           // an int8 Linear's input rows, quantised
  std::vector<float> qscale;         // and their scales
  void EnsureThreads(int n);
};

// C[m, n] += A[m, k] * B[n, k]^T  ("NT": B is a row-major [n, k], e.g. a weight [out, in]).
void GemmNT(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc,
            float alpha, GemmScratch* s);
// C[m, n] += A[m, k] * B[k, n]  ("NN").
void GemmNN(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc,
            float alpha, GemmScratch* s);

// Grows `s` so that GemmNT/GemmNN of up to [m, n] x k need no allocation.
void ReserveGemm(int m, int n, int k, GemmScratch* s);

// A weight W[out, in] packed once, at load, into the panels of the sgemm kernel
// (sgemm.h), or as int8 codes into those of the int8 kernel (qgemm.h), so products do
// not re-pack it.
class PackedWeight {
 public:
  PackedWeight() = default;
  // w: row-major [out, in]; several weights may be stacked along out.
  static PackedWeight Pack(const float* w, int out, int in);
  static PackedWeight PackStacked(const std::vector<const float*>& ws, const std::vector<int>& outs, int in);
  // qs[i]: int8 codes [outs[i], in] with per-row scales[i] (qgemm.h), stacked along out.
  static PackedWeight PackInt8Stacked(const std::vector<const int8_t*>& qs,
                                      const std::vector<const float*>& scales, const std::vector<int>& outs,
                                      int in);

  bool int8() const { return int8_; }
  int out() const { return int8_ ? q_.out() : w_.out(); }
  int in() const { return int8_ ? q_.in() : w_.in(); }
  int kc() const { return in(); }  // depth of the packed panels
  const SgemmWeight& sgemm() const { return w_; }
  const QWeight& qgemm() const { return q_; }
  size_t bytes() const { return int8_ ? q_.bytes() : w_.bytes(); }

 private:
  bool int8_ = false;
  SgemmWeight w_;
  QWeight q_;
};

// Y[rows, out] = X[rows, in] * W^T + bias (bias may be null); the weight's column
// panels are split across the threads of SetModelThreads(). Each row's values depend
// only on that row of X (not on `rows`, the row's place or the threads): sgemm.h, and
// for an int8 weight qgemm.h (X's rows quantised at run time, on the int8 kernel that
// runs beside the active fp32 one: Int8KernelFor(ActiveGemmKernel())).
void Linear(int rows, const float* x, int ldx, const PackedWeight& w, const float* bias, float* y, int ldy,
            GemmContext* ctx);

// Sizes ctx for the model's threads and, for an int8 w, for quantising up to `rows`
// rows of its input (and of any int8 weight with as many inputs or fewer).
void ReserveLinear(int rows, const PackedWeight& w, GemmContext* ctx);

// Threads used by Linear and the parallel loops (>= 1).
int ModelThreads();

}  // namespace embert::model

#endif  // EMBERT_MODEL_SRC_GEMM_H_
