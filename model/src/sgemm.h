// The model's fp32 product on pre-packed weights: Y[rows, out] = X[rows, in] * W^T + bias,
// with a register-tiled micro-kernel on W streamed from panels packed at load and X
// broadcast; the kernel (AVX-512, AVX2 + FMA or generic) is chosen at run time
// (embert/model/gemm_kernel.h, the tiles in sgemm_tiles.h).
//
// Every output element is one fused (avx512, avx2) or unfused (generic) multiply-add chain
// over k = 0 .. in-1 in order, started from the bias (or 0). So the value of a row does
// not depend on how many rows are in the call, where the row sits, how the columns are
// split across threads, or the tiling; only on the kernel.
#ifndef EMBERT_MODEL_SRC_SGEMM_H_
#define EMBERT_MODEL_SRC_SGEMM_H_

#include <cstddef>
#include <vector>

#include "embert/model/gemm_kernel.h"

namespace embert::model {

// outputs per packed panel (four 16-float vectors)
inline constexpr int kSgemmPanel = 64;

// A weight W[out, in] packed once into panels of kSgemmPanel outputs: panel p holds
// outputs [64p, 64p + width) k-major (for each k, `width` floats), width = 64 but for the
// last panel, whose width is rounded up to 16 and zero-padded. 64-byte aligned.
class SgemmWeight {
 public:
  SgemmWeight() = default;
  // ws[i]: row-major [outs[i], in]; the weights are stacked along out in that order.
  static SgemmWeight PackStacked(const std::vector<const float*>& ws, const std::vector<int>& outs, int in);
  static SgemmWeight Pack(const float* w, int out, int in) { return PackStacked({w}, {out}, in); }

  int out() const { return out_; }
  int in() const { return in_; }
  int panels() const { return (out_ + kSgemmPanel - 1) / kSgemmPanel; }
  // the packed panel p (p < panels()), `PanelWidth(p) * in` floats
  const float* panel(int p) const { return data_.data() + static_cast<size_t>(p) * kSgemmPanel * in_; }
  int PanelWidth(int p) const;
  size_t bytes() const { return data_.size() * sizeof(float); }

 private:
  // 64-byte aligned storage (copies stay aligned)
  struct Aligned64 {
    using value_type = float;
    template <typename U>
    struct rebind {
      using other = Aligned64;
    };
    Aligned64() = default;
    float* allocate(size_t n);
    void deallocate(float* p, size_t n);
    bool operator==(const Aligned64&) const { return true; }
  };
  int out_ = 0, in_ = 0;
  std::vector<float, Aligned64> data_;
};

// Y[rows, c] = X[rows, :] * W[c, :]^T + bias[c] (bias may be null: 0) for the output
// columns c of panels [p0, p1); the other columns of Y are not touched. x: [rows, in]
// with stride ldx, y: [rows, out] with stride ldy (y must not overlap x). Allocates
// nothing. `kernel` defaults to the active one; one that is not available runs generic.
void SgemmPanels(int rows, const float* x, size_t ldx, const SgemmWeight& w, const float* bias, float* y,
                 size_t ldy, int p0, int p1, GemmKernel kernel = ActiveGemmKernel());

// The whole product, on the calling thread.
inline void Sgemm(int rows, const float* x, size_t ldx, const SgemmWeight& w, const float* bias, float* y,
                  size_t ldy, GemmKernel kernel = ActiveGemmKernel()) {
  SgemmPanels(rows, x, ldx, w, bias, y, ldy, 0, w.panels(), kernel);
}

}  // namespace embert::model

#endif  // EMBERT_MODEL_SRC_SGEMM_H_
