// The portable int8 tile and row quantiser: plain C++ at the build's base instruction set.
#include <cmath>

#include "qgemm_tiles.h"

namespace embert::model::qgemm {
namespace {

void GenericQuantize(const float* x, int in, int padded, uint8_t* q, float* scale) {
  float amax = 0, poison = 0;
  for (int k = 0; k < in; ++k) {
    amax = std::max(amax, std::fabs(x[k]));
    poison += x[k] - x[k];  // NaN once some x is infinite or NaN
  }
  *scale = RowScale(amax, poison == 0);
  const bool codes = *scale > 0;  // false for 0 and NaN
  for (int k = 0; k < in; ++k) q[k] = static_cast<uint8_t>(codes ? Code(x[k], *scale) : 0);
  for (int k = in; k < padded; ++k) q[k] = 0;
}

template <int MR, int NV>
void GenericTile(const Tile& t) {
  constexpr int kW = NV * kLanes;
  int32_t acc[MR][kW] = {};
  for (int quad = 0; quad < t.quads; ++quad) {
    const int8_t* wq = t.w + static_cast<size_t>(quad) * kW * 4;
    for (int i = 0; i < MR; ++i) {
      const int8_t* xq = reinterpret_cast<const int8_t*>(t.x + static_cast<size_t>(i) * t.ldx) + 4 * quad;
      const int x0 = xq[0], x1 = xq[1], x2 = xq[2], x3 = xq[3];
      for (int c = 0; c < kW; ++c) {
        const int8_t* wc = wq + 4 * c;
        acc[i][c] += x0 * wc[0] + x1 * wc[1] + x2 * wc[2] + x3 * wc[3];
      }
    }
  }
  const int cols = std::min(t.valid, kW);
  for (int i = 0; i < MR; ++i) {
    float* yr = t.y + static_cast<size_t>(i) * t.ldy;
    for (int c = 0; c < cols; ++c) {
      yr[c] = Dequantize(acc[i][c], t.xscale[i], t.wscale[c], t.bias != nullptr ? t.bias + c : nullptr);
    }
  }
}

template <int MR, int NV>
struct GenericK {
  static void Run(const Tile& t) { GenericTile<MR, NV>(t); }
};

constexpr Kernel kGeneric = MakeKernel<GenericK>(GenericQuantize);

}  // namespace

const Kernel& GenericKernel() { return kGeneric; }

}  // namespace embert::model::qgemm
