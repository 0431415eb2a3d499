// The AVX2 int8 tile: blocks of up to 3 rows x 16 outputs of int32 ymm accumulators; per 4 k,
// vpsignb moves each activation's sign onto the weights, vpmaddubsw multiplies |x| (u8) by
// them into int16 pairs (at most 2 * 127 * 127, so never saturated) and vpmaddwd sums the
// pairs into int32. And the row quantiser (s8 codes). Only its own functions carry
// target("avx2"); qgemm.cc runs them only where cpuid reports AVX2.
#include "qgemm_tiles.h"

#if defined(__x86_64__)
#include <immintrin.h>

#include <cstring>

#define EMBERT_AVX2 __attribute__((target("avx2")))

namespace embert::model::qgemm {
namespace {

// lanes [0, n) of an 8-lane mask, from a table
alignas(64) constexpr int kMaskTable[16] = {-1, -1, -1, -1, -1, -1, -1, -1, 0, 0, 0, 0, 0, 0, 0, 0};
EMBERT_AVX2 inline __m256i Mask8(int n) {
  return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(kMaskTable + 8 - std::clamp(n, 0, 8)));
}

EMBERT_AVX2 float HorizontalMax(__m256 v) {
  __m128 m = _mm_max_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  m = _mm_max_ps(m, _mm_movehl_ps(m, m));
  m = _mm_max_ss(m, _mm_shuffle_ps(m, m, 1));
  return _mm_cvtss_f32(m);
}

EMBERT_AVX2 void Avx2Quantize(const float* x, int in, int padded, uint8_t* q, float* scale) {
  const __m256 sign = _mm256_set1_ps(-0.0f);
  __m256 amax = _mm256_setzero_ps(), poison = _mm256_setzero_ps();
  for (int k = 0; k < in; k += 8) {
    const __m256 v = _mm256_maskload_ps(x + k, Mask8(in - k));
    amax = _mm256_max_ps(amax, _mm256_andnot_ps(sign, v));
    poison = _mm256_add_ps(poison, _mm256_sub_ps(v, v));
  }
  alignas(32) float lanes[8];
  _mm256_store_ps(lanes, poison);
  float p = 0;
  for (float l : lanes) p += l;
  *scale = RowScale(HorizontalMax(amax), p == 0);
  if (!(*scale > 0)) {
    std::memset(q, 0, static_cast<size_t>(padded));
    return;
  }
  const __m256 s = _mm256_set1_ps(*scale);
  const __m256i lo = _mm256_set1_epi32(-127), hi = _mm256_set1_epi32(127);
  alignas(32) int32_t codes[8];
  for (int k = 0; k < padded; k += 8) {
    // the padding past `in` loads as 0: code 0
    const __m256 v = _mm256_maskload_ps(x + k, Mask8(in - k));
    const __m256i c = _mm256_min_epi32(_mm256_max_epi32(_mm256_cvtps_epi32(_mm256_div_ps(v, s)), lo), hi);
    _mm256_store_si256(reinterpret_cast<__m256i*>(codes), c);
    for (int i = 0; i < std::min(8, padded - k); ++i) q[k + i] = static_cast<uint8_t>(codes[i]);
  }
}

// rows [r0, r0 + R) x columns [16 g, 16 g + 16) over all of k: 2R accumulators
template <int R>
EMBERT_AVX2 void Avx2Block(const Tile& t, int r0, int g) {
  __m256i acc[R][2];
  for (int i = 0; i < R; ++i) acc[i][0] = acc[i][1] = _mm256_setzero_si256();
  const __m256i ones = _mm256_set1_epi16(1);
  const uint8_t* x = t.x + static_cast<size_t>(r0) * t.ldx;
  const int8_t* w = t.w + g * kLanes * 4;
  const size_t step = static_cast<size_t>(t.width) * 4;
  for (int quad = 0; quad < t.quads; ++quad, x += 4, w += step) {
    const __m256i w0 = _mm256_load_si256(reinterpret_cast<const __m256i*>(w));
    const __m256i w1 = _mm256_load_si256(reinterpret_cast<const __m256i*>(w + 32));
    for (int i = 0; i < R; ++i) {
      int32_t four;
      std::memcpy(&four, x + static_cast<size_t>(i) * t.ldx, 4);
      const __m256i xi = _mm256_set1_epi32(four);
      const __m256i xa = _mm256_abs_epi8(xi);
      const __m256i p0 = _mm256_madd_epi16(_mm256_maddubs_epi16(xa, _mm256_sign_epi8(w0, xi)), ones);
      const __m256i p1 = _mm256_madd_epi16(_mm256_maddubs_epi16(xa, _mm256_sign_epi8(w1, xi)), ones);
      acc[i][0] = _mm256_add_epi32(acc[i][0], p0);
      acc[i][1] = _mm256_add_epi32(acc[i][1], p1);
    }
  }
  for (int h = 0; h < 2; ++h) {
    const int c = g * kLanes + h * 8;
    const __m256i m = Mask8(t.valid - c);
    const __m256 ws = _mm256_loadu_ps(t.wscale + c);
    const __m256 b = t.bias != nullptr ? _mm256_maskload_ps(t.bias + c, m) : _mm256_setzero_ps();
    for (int i = 0; i < R; ++i) {
      // float(acc) * (xscale * wscale) + bias, rounded as the generic tile rounds it
      const __m256 s = _mm256_mul_ps(_mm256_set1_ps(t.xscale[r0 + i]), ws);
      __m256 v = _mm256_mul_ps(_mm256_cvtepi32_ps(acc[i][h]), s);
      if (t.bias != nullptr) v = _mm256_add_ps(v, b);
      _mm256_maskstore_ps(t.y + static_cast<size_t>(r0 + i) * t.ldy + c, m, v);
    }
  }
}

template <int MR, int NV>
EMBERT_AVX2 void Avx2Tile(const Tile& t) {
  for (int g = 0; g < NV; ++g) {
    if (g * kLanes >= t.valid) break;
    if constexpr (MR <= 3) {
      Avx2Block<MR>(t, 0, g);
    } else {
      Avx2Block<3>(t, 0, g);
      Avx2Block<MR - 3>(t, 3, g);
    }
  }
}

template <int MR, int NV>
struct Avx2K {
  static void Run(const Tile& t) { Avx2Tile<MR, NV>(t); }
};

constexpr Kernel kAvx2 = MakeKernel<Avx2K>(Avx2Quantize);

}  // namespace

const Kernel* Avx2Kernel() { return &kAvx2; }

}  // namespace embert::model::qgemm

#else

namespace embert::model::qgemm {
const Kernel* Avx2Kernel() { return nullptr; }
}  // namespace embert::model::qgemm

#endif
