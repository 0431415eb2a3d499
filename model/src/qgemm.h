// The model's int8 product on pre-packed weights: Y[rows, out] = dequant(Xq[rows, in] * Wq^T) + bias.
//
// Weights are quantised per output row, symmetric: scale_w[o] = max_k |W[o, k]| / 127 and
// Wq[o, k] = round(W[o, k] / scale_w[o]) in [-127, 127]; activations per row at run time, the
// same way (scale_x[r] = max_k |X[r, k]| / 127). round is to nearest, ties to even, and a row
// of zeros has scale 0 and codes 0. train/embert/quantize.py does exactly this.
//
// The products are exact int32 sums acc[r, o] = sum_k Xq[r, k] * Wq[o, k], on one of three
// kernels chosen with the fp32 one (embert/model/gemm_kernel.h, Int8KernelFor):
//   avx512-vnni  vpdpbusd (u8 x s8 -> s32). It needs an unsigned operand, so activations are
//                stored as Xq + 128 and each output subtracts 128 * sum_k Wq[o, k], fixed at pack.
//   avx2         vpmaddubsw + vpmaddwd on |Xq| and Wq with Xq's sign (vpsignb): every pair of
//                products is at most 2 * 127 * 127 < 2^15, so the int16 step never saturates.
//   generic      plain C++.
// All three give the same acc, and every output is then
//   Y[r, o] = float(acc[r, o]) * (scale_x[r] * scale_w[o]) + bias[o]
// rounded as written (each multiply and add on its own, no fused multiply-add), so the kernels
// agree to the bit. A row whose max |X| is not finite gets scale NaN: its outputs are NaN.
#ifndef EMBERT_MODEL_SRC_QGEMM_H_
#define EMBERT_MODEL_SRC_QGEMM_H_

#include <cstddef>
#include <cstdint>
#include <vector>

#include "embert/model/gemm_kernel.h"

namespace embert::model {

// outputs per packed panel, as in sgemm.h
inline constexpr int kQgemmPanel = 64;

// The int8 kernels. avx512-vnni runs under GemmKernel::kAvx512 where the CPU has AVX512-VNNI
// and AVX512-BW; without them kAvx512 runs the avx2 int8 kernel.
enum class Int8Kernel { kGeneric, kAvx2, kAvx512Vnni };

// "generic", "avx2" or "avx512-vnni".
const char* Int8KernelName(Int8Kernel kernel);
// The int8 kernel that runs beside the fp32 kernel `kernel` on this CPU (generic if
// `kernel` is not available).
Int8Kernel Int8KernelFor(GemmKernel kernel);
// Whether this binary has the kernel and this CPU runs it. generic: always.
bool Int8KernelAvailable(Int8Kernel kernel);

// Quantises each row of w [out, in] (row-major): q [out, in] codes and scale [out] as above.
void QuantizeWeightRows(const float* w, int out, int in, int8_t* q, float* scale);

// Int8 weights W[out, in] with per-row scales, packed once into panels of kQgemmPanel outputs:
// panel p holds outputs [64p, 64p + width), for each group of 4 k (in rounded up to a multiple
// of 4, zero-padded) `width` x 4 bytes, the 4 codes of one output together; width = 64 but for
// the last panel (rounded up to 16, zero-padded). 64-byte aligned.
class QWeight {
 public:
  QWeight() = default;
  // qs[i]: codes [outs[i], in], row-major, with scales[i] [outs[i]]; stacked along out in order.
  static QWeight PackStacked(const std::vector<const int8_t*>& qs, const std::vector<const float*>& scales,
                             const std::vector<int>& outs, int in);

  int out() const { return out_; }
  int in() const { return in_; }
  int quads() const { return (in_ + 3) / 4; }
  int panels() const { return (out_ + kQgemmPanel - 1) / kQgemmPanel; }
  int PanelWidth(int p) const;
  // panel p: quads() x PanelWidth(p) x 4 codes
  const int8_t* panel(int p) const {
    return reinterpret_cast<const int8_t*>(data_.data()) + static_cast<size_t>(p) * kQgemmPanel * 4 * quads();
  }
  // [panels() * 64], zero past out(): the scales, and 128 * sum_k Wq[o, k] (the vnni correction)
  const float* scales() const { return scale_.data(); }
  const int32_t* shift_sums() const { return shift_sum_.data(); }
  size_t bytes() const { return data_.size() * 64 + scale_.size() * sizeof(float) + shift_sum_.size() * 4; }

 private:
  struct alignas(64) Line {
    uint8_t b[64];
  };
  int out_ = 0, in_ = 0;
  std::vector<Line> data_;
  std::vector<float> scale_;
  std::vector<int32_t> shift_sum_;
};

// Bytes a quantised row of `in` values takes (in rounded up to a multiple of 4).
inline size_t QuantizedRowBytes(int in) { return static_cast<size_t>((in + 3) / 4) * 4; }

// Quantises rows of x [rows, in] (stride ldx) into q (stride ldq >= QuantizedRowBytes(in)) and
// scale [rows], in the layout `kernel` reads (avx512-vnni: code + 128 as u8; else the s8 code).
// The padding up to QuantizedRowBytes(in) gets the code 0.
void QuantizeRows(int rows, const float* x, size_t ldx, int in, uint8_t* q, size_t ldq, float* scale,
                  Int8Kernel kernel);

// Y[rows, c] = float(acc) * (xscale[r] * w.scales()[c]) + bias[c] (bias may be null) for the
// output columns c of panels [p0, p1), from rows QuantizeRows wrote for the same kernel; the
// other columns of Y are not touched. Allocates nothing. Here and in QuantizeRows a kernel
// that is not available runs generic, so the two stay consistent.
void QgemmPanels(int rows, const uint8_t* q, size_t ldq, const float* xscale, const QWeight& w,
                 const float* bias, float* y, size_t ldy, int p0, int p1, Int8Kernel kernel);

}  // namespace embert::model

#endif  // EMBERT_MODEL_SRC_QGEMM_H_
