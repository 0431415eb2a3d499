// Matrix products for the model, on Eigen's GEBP kernels with caller-owned
// packing buffers so that the step path never allocates once warmed up.
// All matrices are row-major float with explicit leading dimensions.
#ifndef EMBERT_MODEL_SRC_GEMM_H_
#define EMBERT_MODEL_SRC_GEMM_H_

#include <cstddef>
#include <vector>

namespace embert::model {

// Packing buffers of one thread; grow on first use of a shape, then reused.
struct GemmScratch {
  std::vector<float> block_a;
  std::vector<float> block_b;
};

// Per-OpenMP-thread scratch for the threaded products.
struct GemmContext {
  std::vector<GemmScratch> threads;  // one per thread, sized by EnsureThreads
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

// Y[rows, out] = X[rows, in] * W[out, in]^T + bias (bias may be null), the
// output columns split across the threads of SetModelThreads().
void Linear(int rows, int out, int in, const float* x, int ldx, const float* w, const float* bias, float* y,
            int ldy, GemmContext* ctx);

// Threads used by Linear and the parallel loops (>= 1).
int ModelThreads();

}  // namespace embert::model

#endif  // EMBERT_MODEL_SRC_GEMM_H_
