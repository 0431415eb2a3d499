// The int8 micro-kernels behind qgemm.h, one translation unit per instruction set:
// qgemm_generic.cc, qgemm_avx2.cc and qgemm_avx512.cc, compiled at the build's base ISA with
// their kernels marked __attribute__((target(...))) (as sgemm_tiles.h), and with
// -ffp-contract=off so that the dequantisation rounds the same in all three.
#ifndef EMBERT_MODEL_SRC_QGEMM_TILES_H_
#define EMBERT_MODEL_SRC_QGEMM_TILES_H_

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

namespace embert::model::qgemm {

// rows per tile
inline constexpr int kMr = 6;
// outputs per column group (16 int32 lanes); a panel is up to 4 groups
inline constexpr int kLanes = 16;
inline constexpr int kMaxGroups = 4;

// the arguments of one tile: rows [0, MR) of x and y, one whole panel (all of k)
struct Tile {
  const uint8_t* x;  // quantised row 0 (the kernel's layout)
  size_t ldx;
  const float* xscale;  // [MR]
  const int8_t* w;      // the panel: quads x width x 4 codes
  int width;            // the panel's packed width (multiple of 16)
  int valid;            // columns of y to write (<= width)
  int quads;
  const float* wscale;   // at panel column 0, width entries
  const int32_t* shift;  // 128 * sum_k Wq at panel column 0 (vnni), width entries
  const float* bias;     // at panel column 0, or null
  float* y;              // y at (row 0, panel column 0)
  size_t ldy;
};

using TileFn = void (*)(const Tile&);
// one row of qgemm.h's QuantizeRows
using QuantizeFn = void (*)(const float* x, int in, int padded, uint8_t* q, float* scale);

// fns[MR - 1][NV - 1]: the tile of MR rows and NV column groups, and the row quantiser
struct Kernel {
  TileFn fns[kMr][kMaxGroups];
  QuantizeFn quantize;
};

// columns [16j, 16j + 16) of a row of width `valid`: how many are real
inline int Lanes(int valid, int j) { return std::clamp(valid - j * kLanes, 0, kLanes); }

// The row's scale from its largest |x|: amax / 127, 0 for a zero row, NaN if some x is not
// finite (so that the row's outputs are NaN and the model's finiteness checks see them).
inline float RowScale(float amax, bool finite) {
  return finite ? amax / 127.0f : std::numeric_limits<float>::quiet_NaN();
}

// The code of x at a scale that is neither 0 nor NaN: round(x / scale), ties to even (the
// default rounding mode), clamped to [-127, 127].
inline int Code(float x, float scale) {
  return static_cast<int>(std::clamp(std::nearbyint(x / scale), -127.0f, 127.0f));
}

// Y = float(acc) * (xscale * wscale) + bias, each operation rounded on its own
inline float Dequantize(int32_t acc, float xscale, float wscale, const float* bias) {
  const float v = static_cast<float>(acc) * (xscale * wscale);
  return bias != nullptr ? v + *bias : v;
}

// Each kernel; null where this build has none (not x86-64). Calling a vector kernel on a CPU
// without its instructions is undefined: qgemm.cc checks first.
const Kernel& GenericKernel();
const Kernel* Avx2Kernel();
const Kernel* Avx512VnniKernel();

// the table of fns[MR - 1][NV - 1] = K<MR, NV>::Run
template <template <int, int> class K>
constexpr Kernel MakeKernel(QuantizeFn quantize) {
  return {{
              {K<1, 1>::Run, K<1, 2>::Run, K<1, 3>::Run, K<1, 4>::Run},
              {K<2, 1>::Run, K<2, 2>::Run, K<2, 3>::Run, K<2, 4>::Run},
              {K<3, 1>::Run, K<3, 2>::Run, K<3, 3>::Run, K<3, 4>::Run},
              {K<4, 1>::Run, K<4, 2>::Run, K<4, 3>::Run, K<4, 4>::Run},
              {K<5, 1>::Run, K<5, 2>::Run, K<5, 3>::Run, K<5, 4>::Run},
              {K<6, 1>::Run, K<6, 2>::Run, K<6, 3>::Run, K<6, 4>::Run},
          },
          quantize};
}

}  // namespace embert::model::qgemm

#endif  // EMBERT_MODEL_SRC_QGEMM_TILES_H_
