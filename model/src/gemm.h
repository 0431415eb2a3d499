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

// A weight W[out, in] packed once, at load, into the GEBP kernel's panel
// layout (blocks of mc rows by kc columns), so products do not re-pack it.
class PackedWeight {
 public:
  PackedWeight() = default;
  // w: row-major [out, in]; several weights may be stacked along out.
  static PackedWeight Pack(const float* w, int out, int in);
  static PackedWeight PackStacked(const std::vector<const float*>& ws, const std::vector<int>& outs, int in);

  int out() const { return out_; }
  int in() const { return in_; }
  int kc() const { return kc_; }
  int mc() const { return mc_; }
  const float* block(int i_block, int k_block) const;  // packed [mc x kc] panel
  size_t bytes() const { return data_.size() * sizeof(float); }

 private:
  int out_ = 0, in_ = 0, kc_ = 0, mc_ = 0, k_blocks_ = 0;
  std::vector<float> data_;
  size_t align_ = 0;
  std::vector<size_t> offsets_;  // per (i_block, k_block)
};

// Y[rows, out] = X[rows, in] * W^T + bias (bias may be null); the weight's row
// blocks are split across the threads of SetModelThreads().
void Linear(int rows, const float* x, int ldx, const PackedWeight& w, const float* bias, float* y, int ldy,
            GemmContext* ctx);

// Grows each thread's scratch so that Linear on up to `rows` rows needs no allocation.
void ReserveLinear(int rows, const PackedWeight& w, GemmContext* ctx);

// Threads used by Linear and the parallel loops (>= 1).
int ModelThreads();

}  // namespace embert::model

#endif  // EMBERT_MODEL_SRC_GEMM_H_
