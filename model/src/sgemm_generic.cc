// The portable tile: plain C++ at the build's base instruction set, compiled with
// -ffp-contract=off so that every multiply-add stays unfused in every tile shape.
#include <algorithm>
#include <cstring>

#include "sgemm_tiles.h"

namespace embert::model::sgemm {
namespace {

template <int MR, int NV>
void GenericTile(const Tile& t) {
  float acc[MR][NV * kLanes];
  for (int i = 0; i < MR; ++i) {
    for (int c = 0; c < NV * kLanes; ++c) {
      if (c >= t.valid) {
        acc[i][c] = 0;
      } else if (t.first) {
        acc[i][c] = t.bias != nullptr ? t.bias[c] : 0.0f;
      } else {
        acc[i][c] = t.y[static_cast<size_t>(i) * t.ldy + static_cast<size_t>(c)];
      }
    }
  }
  for (int k = 0; k < t.kc; ++k) {
    const float* wk = t.w + static_cast<size_t>(k) * static_cast<size_t>(t.width);
    for (int i = 0; i < MR; ++i) {
      const float xi = t.x[static_cast<size_t>(i) * t.ldx + static_cast<size_t>(k)];
      for (int c = 0; c < NV * kLanes; ++c) acc[i][c] = acc[i][c] + xi * wk[c];
    }
  }
  for (int i = 0; i < MR; ++i) {
    std::memcpy(t.y + static_cast<size_t>(i) * t.ldy, acc[i],
                sizeof(float) * static_cast<size_t>(std::min(t.valid, NV * kLanes)));
  }
}

template <int MR, int NV>
struct GenericK {
  static void Run(const Tile& t) { GenericTile<MR, NV>(t); }
};

constexpr TileTable kGeneric = MakeTileTable<GenericK>();

}  // namespace

const TileTable& GenericTiles() { return kGeneric; }

}  // namespace embert::model::sgemm
