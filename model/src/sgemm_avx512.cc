// The AVX-512 tile: 6 rows x 64 outputs of zmm accumulators, W streamed from the panel,
// X broadcast. Only its own functions carry target("avx512f"); gemm_kernel.cc runs them
// only where cpuid reports AVX-512F.
#include "sgemm_tiles.h"

#if defined(__x86_64__)
#include <immintrin.h>

#define EMBERT_AVX512 __attribute__((target("avx512f")))

namespace embert::model::sgemm {
namespace {

EMBERT_AVX512 inline __mmask16 Mask(int lanes) { return static_cast<__mmask16>((1u << lanes) - 1u); }

template <int MR, int NV>
EMBERT_AVX512 void Avx512Tile(const Tile& t) {
  __m512 acc[MR][NV];
  __mmask16 mask[NV];
  for (int j = 0; j < NV; ++j) mask[j] = Mask(Lanes(t.valid, j));
  if (t.first) {
    for (int j = 0; j < NV; ++j) {
      const __m512 b =
          t.bias != nullptr ? _mm512_maskz_loadu_ps(mask[j], t.bias + j * kLanes) : _mm512_setzero_ps();
      for (int i = 0; i < MR; ++i) acc[i][j] = b;
    }
  } else {
    for (int i = 0; i < MR; ++i) {
      for (int j = 0; j < NV; ++j) {
        acc[i][j] = _mm512_maskz_loadu_ps(mask[j], t.y + static_cast<size_t>(i) * t.ldy + j * kLanes);
      }
    }
  }
  const float* x = t.x;
  const float* w = t.w;
  const size_t ldx = t.ldx;
  const size_t width = static_cast<size_t>(t.width);
  const char* pf = t.pf;
  for (int k = 0; k < t.kc; pf += 64) {
    _mm_prefetch(pf, _MM_HINT_T1);
    for (const int end = std::min(t.kc, k + t.pf_every); k < end; ++k, ++x, w += width) {
      __m512 wv[NV];
      for (int j = 0; j < NV; ++j) wv[j] = _mm512_load_ps(w + j * kLanes);
      for (int i = 0; i < MR; ++i) {
        const __m512 xi = _mm512_set1_ps(x[static_cast<size_t>(i) * ldx]);
        for (int j = 0; j < NV; ++j) acc[i][j] = _mm512_fmadd_ps(xi, wv[j], acc[i][j]);
      }
    }
  }
  for (int i = 0; i < MR; ++i) {
    for (int j = 0; j < NV; ++j) {
      _mm512_mask_storeu_ps(t.y + static_cast<size_t>(i) * t.ldy + j * kLanes, mask[j], acc[i][j]);
    }
  }
}

template <int MR, int NV>
struct Avx512K {
  static void Run(const Tile& t) { Avx512Tile<MR, NV>(t); }
};

constexpr TileTable kAvx512 = MakeTileTable<Avx512K>();

}  // namespace

const TileTable* Avx512Tiles() { return &kAvx512; }

}  // namespace embert::model::sgemm

#else

namespace embert::model::sgemm {
const TileTable* Avx512Tiles() { return nullptr; }
}  // namespace embert::model::sgemm

#endif
