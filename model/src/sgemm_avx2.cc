// The AVX2 + FMA tile: 6 rows x 16 outputs of ymm accumulators (wider for short row
// tiles), W streamed from the panel, X broadcast. Only its own functions carry
// target("avx2,fma"); gemm_kernel.cc runs them only where cpuid reports AVX2 and FMA.
#include "sgemm_tiles.h"

#if defined(__x86_64__)
#include <immintrin.h>

#define EMBERT_AVX2 __attribute__((target("avx2,fma")))

namespace embert::model::sgemm {
namespace {

// lanes [0, n) of an AVX2 mask, from a table (a constant kept in a register for the mask
// would be one register too many for the 6 x 16 tile)
alignas(64) constexpr int kMaskTable[16] = {-1, -1, -1, -1, -1, -1, -1, -1, 0, 0, 0, 0, 0, 0, 0, 0};
EMBERT_AVX2 inline __m256i Mask8(int n) {
  return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(kMaskTable + 8 - std::clamp(n, 0, 8)));
}

template <int MR, int NH>
struct Avx2Acc {
  __m256 v[MR][NH];
};

// The k loop of an MR x 8NH block: NH panel vectors loaded per k, X broadcast per row,
// one line of the next block prefetched every pf_every k from `next_pf` on. Its own
// function taking and returning the accumulators by value: written inline in
// Avx2Groups, gcc kept them in memory and stored all 12 on every k.
template <int MR, int NH>
EMBERT_AVX2 __attribute__((always_inline)) inline Avx2Acc<MR, NH> Avx2Loop(Avx2Acc<MR, NH> a, const float* x,
                                                                           size_t ldx, const float* w,
                                                                           size_t width, int kc,
                                                                           const char* pf, int pf_every,
                                                                           int next_pf) {
  for (int k = 0; k < kc; ++k, ++x, w += width) {
    if (k == next_pf) {
      _mm_prefetch(pf, _MM_HINT_T1);
      pf += 64;
      next_pf += pf_every;
    }
    __m256 wv[NH];
    for (int h = 0; h < NH; ++h) wv[h] = _mm256_load_ps(w + h * 8);
    for (int i = 0; i < MR; ++i) {
      const __m256 xi = _mm256_broadcast_ss(x + static_cast<size_t>(i) * ldx);
      for (int h = 0; h < NH; ++h) a.v[i][h] = _mm256_fmadd_ps(xi, wv[h], a.v[i][h]);
    }
  }
  return a;
}

// Columns [16 g0, 16 (g0 + G)) of an MR-row tile: MR x 2G ymm accumulators (at most 12
// of the 16 registers). Each output is the same fused chain over k, from the bias or y,
// as the AVX-512 tile's, so both give the same bits.
template <int MR, int G>
EMBERT_AVX2 void Avx2Groups(const Tile& t, int g0, bool prefetch) {
  constexpr int NH = 2 * G;  // 8-float halves
  static_assert(MR * NH <= 12, "accumulators must leave registers for W and X");
  const int c0 = g0 * kLanes;
  Avx2Acc<MR, NH> acc;
  for (int i = 0; i < MR; ++i) {
    for (int h = 0; h < NH; ++h) {
      const int c = c0 + h * 8;
      const float* from =
          t.first ? t.bias + c : t.y + static_cast<size_t>(i) * t.ldy + static_cast<size_t>(c);
      acc.v[i][h] =
          t.first && t.bias == nullptr ? _mm256_setzero_ps() : _mm256_maskload_ps(from, Mask8(t.valid - c));
    }
  }
  acc = Avx2Loop<MR, NH>(acc, t.x, t.ldx, t.w + c0, static_cast<size_t>(t.width), t.kc, t.pf, t.pf_every,
                         prefetch ? 0 : t.kc);
  for (int i = 0; i < MR; ++i) {
    for (int h = 0; h < NH; ++h) {
      const int c = c0 + h * 8;
      _mm256_maskstore_ps(t.y + static_cast<size_t>(i) * t.ldy + static_cast<size_t>(c), Mask8(t.valid - c),
                          acc.v[i][h]);
    }
  }
}

// An MR-row tile over NV 16-float column groups, G groups at a time: 6 x 16 for full
// row tiles, wider for the short ones so that even a 1-row tile keeps 8 chains in flight.
// The next block's prefetch rides on the first pass over k.
template <int MR, int NV>
EMBERT_AVX2 void Avx2Tile(const Tile& t) {
  constexpr int G = std::clamp(6 / MR, 1, NV);
  constexpr int kFull = NV / G, kRest = NV % G;
  for (int c = 0; c < kFull; ++c) Avx2Groups<MR, G>(t, c * G, c == 0);
  if constexpr (kRest > 0) Avx2Groups<MR, kRest>(t, kFull * G, kFull == 0);
}

template <int MR, int NV>
struct Avx2K {
  static void Run(const Tile& t) { Avx2Tile<MR, NV>(t); }
};

constexpr TileTable kAvx2 = MakeTileTable<Avx2K>();

}  // namespace

const TileTable* Avx2Tiles() { return &kAvx2; }

}  // namespace embert::model::sgemm

#else

namespace embert::model::sgemm {
const TileTable* Avx2Tiles() { return nullptr; }
}  // namespace embert::model::sgemm

#endif
