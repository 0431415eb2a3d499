// The micro-kernels behind sgemm.h, one translation unit per instruction set:
// sgemm_generic.cc (the build's base ISA), sgemm_avx2.cc and sgemm_avx512.cc (compiled at the
// base ISA too, their kernels marked __attribute__((target(...))) so that nothing they
// share with other files, such as std::min, is ever compiled for a newer ISA).
#ifndef EMBERT_MODEL_SRC_SGEMM_TILES_H_
#define EMBERT_MODEL_SRC_SGEMM_TILES_H_

#include <algorithm>
#include <cstddef>

#include "embert/model/gemm_kernel.h"

namespace embert::model::sgemm {

// rows per tile
inline constexpr int kMr = 6;
// floats per column group (one AVX-512 vector); a panel is up to 4 groups
inline constexpr int kLanes = 16;
inline constexpr int kMaxGroups = 4;

// the arguments of one tile: rows [0, MR) of x and y, one panel's k-block
struct Tile {
  const float* x;  // x at (row 0, k0)
  size_t ldx;
  const float* w;  // the panel at k0: kc rows of `width` floats
  int width;       // the panel's packed width (multiple of 16)
  int valid;       // columns of y to write (<= width)
  int kc;
  float* y;  // y at (row 0, panel column 0)
  size_t ldy;
  const float* bias;  // bias at panel column 0, or null
  bool first;         // k0 == 0: start from the bias, else from y
  const char* pf;     // this tile's share of the next block: one line into L2 ...
  int pf_every;       // ... every pf_every k
};

using TileFn = void (*)(const Tile&);

// fns[MR - 1][NV - 1]: the tile of MR rows and NV column groups
struct TileTable {
  TileFn fns[kMr][kMaxGroups];
};

// columns [16j, 16j + 16) of a row of width `valid`: how many are real
inline int Lanes(int valid, int j) { return std::clamp(valid - j * kLanes, 0, kLanes); }

// Each kernel's table; null where this build has no such kernel (not x86-64). Calling a
// vector kernel's tiles on a CPU without its instructions is undefined: gemm_kernel.cc
// checks first.
const TileTable& GenericTiles();
const TileTable* Avx2Tiles();
const TileTable* Avx512Tiles();

// The tiles of `kernel` if GemmKernelAvailable(kernel), else null (gemm_kernel.cc).
const TileTable* TilesOf(GemmKernel kernel);

// the table of fns[MR - 1][NV - 1] = K<MR, NV>::Run
template <template <int, int> class K>
constexpr TileTable MakeTileTable() {
  return {{
      {K<1, 1>::Run, K<1, 2>::Run, K<1, 3>::Run, K<1, 4>::Run},
      {K<2, 1>::Run, K<2, 2>::Run, K<2, 3>::Run, K<2, 4>::Run},
      {K<3, 1>::Run, K<3, 2>::Run, K<3, 3>::Run, K<3, 4>::Run},
      {K<4, 1>::Run, K<4, 2>::Run, K<4, 3>::Run, K<4, 4>::Run},
      {K<5, 1>::Run, K<5, 2>::Run, K<5, 3>::Run, K<5, 4>::Run},
      {K<6, 1>::Run, K<6, 2>::Run, K<6, 3>::Run, K<6, 4>::Run},
  }};
}

}  // namespace embert::model::sgemm

#endif  // EMBERT_MODEL_SRC_SGEMM_TILES_H_
