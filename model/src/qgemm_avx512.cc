// The AVX-512 VNNI int8 tile: 6 rows x 64 outputs of int32 zmm accumulators, one vpdpbusd
// per 4 k, the weight panel streamed and each row's 4 activation bytes broadcast; and the
// row quantiser, writing code + 128 (vpdpbusd's unsigned operand). Only its own functions
// carry target("avx512f,avx512bw,avx512vl,avx512vnni"); qgemm.cc runs them only where cpuid
// reports all four.
#include "qgemm_tiles.h"

#if defined(__x86_64__)
#include <immintrin.h>

#include <cstring>

#define EMBERT_VNNI __attribute__((target("avx512f,avx512bw,avx512vl,avx512vnni")))

namespace embert::model::qgemm {
namespace {

EMBERT_VNNI inline __mmask16 Mask(int lanes) { return static_cast<__mmask16>((1u << lanes) - 1u); }

EMBERT_VNNI void VnniQuantize(const float* x, int in, int padded, uint8_t* q, float* scale) {
  __m512 amax = _mm512_setzero_ps(), poison = _mm512_setzero_ps();
  for (int k = 0; k < in; k += kLanes) {
    const __m512 v = _mm512_maskz_loadu_ps(Mask(std::min(kLanes, in - k)), x + k);
    amax = _mm512_max_ps(amax, _mm512_abs_ps(v));
    poison = _mm512_add_ps(poison, _mm512_sub_ps(v, v));
  }
  const float p = _mm512_reduce_add_ps(poison);
  *scale = RowScale(_mm512_reduce_max_ps(amax), p == 0);
  if (!(*scale > 0)) {
    std::memset(q, 128, static_cast<size_t>(padded));
    return;
  }
  const __m512 s = _mm512_set1_ps(*scale);
  const __m512i lo = _mm512_set1_epi32(-127), hi = _mm512_set1_epi32(127), shift = _mm512_set1_epi32(128);
  for (int k = 0; k < padded; k += kLanes) {
    const int n = std::min(kLanes, padded - k);
    // the padding past `in` loads as 0: code 0
    const __m512 v = _mm512_maskz_loadu_ps(Mask(std::clamp(in - k, 0, kLanes)), x + k);
    __m512i c = _mm512_cvtps_epi32(_mm512_div_ps(v, s));
    c = _mm512_add_epi32(_mm512_min_epi32(_mm512_max_epi32(c, lo), hi), shift);
    _mm_mask_storeu_epi8(q + k, Mask(n), _mm512_cvtepi32_epi8(c));
  }
}

template <int MR, int NV>
struct VnniAcc {
  __m512i v[MR][NV];
};

// The k loop: NV panel vectors loaded per 4 k, each row's 4 bytes broadcast. Its own function
// taking and returning the accumulators by value: written inline in VnniTile, gcc kept them in
// memory and stored all of them on every step.
template <int MR, int NV>
EMBERT_VNNI __attribute__((always_inline)) inline VnniAcc<MR, NV> VnniLoop(VnniAcc<MR, NV> a,
                                                                           const uint8_t* x, size_t ldx,
                                                                           const int8_t* w, size_t step,
                                                                           int quads) {
  for (int quad = 0; quad < quads; ++quad, x += 4, w += step) {
    __m512i wv[NV];
    for (int j = 0; j < NV; ++j) wv[j] = _mm512_load_si512(w + j * 64);
    for (int i = 0; i < MR; ++i) {
      int32_t four;
      std::memcpy(&four, x + static_cast<size_t>(i) * ldx, 4);
      const __m512i xi = _mm512_set1_epi32(four);
      for (int j = 0; j < NV; ++j) a.v[i][j] = _mm512_dpbusd_epi32(a.v[i][j], xi, wv[j]);
    }
  }
  return a;
}

template <int MR, int NV>
EMBERT_VNNI void VnniTile(const Tile& t) {
  VnniAcc<MR, NV> a;
  for (int i = 0; i < MR; ++i) {
    for (int j = 0; j < NV; ++j) a.v[i][j] = _mm512_setzero_si512();
  }
  a = VnniLoop<MR, NV>(a, t.x, t.ldx, t.w, static_cast<size_t>(t.width) * 4, t.quads);
  const auto& acc = a.v;
  for (int j = 0; j < NV; ++j) {
    const __mmask16 m = Mask(Lanes(t.valid, j));
    const __m512 ws = _mm512_loadu_ps(t.wscale + j * kLanes);
    const __m512i sh = _mm512_loadu_si512(t.shift + j * kLanes);
    const __m512 b = t.bias != nullptr ? _mm512_maskz_loadu_ps(m, t.bias + j * kLanes) : _mm512_setzero_ps();
    for (int i = 0; i < MR; ++i) {
      // float(acc) * (xscale * wscale) + bias, rounded as the generic tile rounds it
      const __m512 s = _mm512_mul_ps(_mm512_set1_ps(t.xscale[i]), ws);
      __m512 v = _mm512_mul_ps(_mm512_cvtepi32_ps(_mm512_sub_epi32(acc[i][j], sh)), s);
      if (t.bias != nullptr) v = _mm512_add_ps(v, b);
      _mm512_mask_storeu_ps(t.y + static_cast<size_t>(i) * t.ldy + j * kLanes, m, v);
    }
  }
}

template <int MR, int NV>
struct VnniK {
  static void Run(const Tile& t) { VnniTile<MR, NV>(t); }
};

constexpr Kernel kVnni = MakeKernel<VnniK>(VnniQuantize);

}  // namespace

const Kernel* Avx512VnniKernel() { return &kVnni; }

}  // namespace embert::model::qgemm

#else

namespace embert::model::qgemm {
const Kernel* Avx512VnniKernel() { return nullptr; }
}  // namespace embert::model::qgemm

#endif
