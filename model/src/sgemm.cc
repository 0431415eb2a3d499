// The packed-weight product of sgemm.h. Compiled with -ffp-contract=off so that the
// portable kernel's multiply-adds stay unfused in every tile shape.
#include "sgemm.h"

#include <algorithm>
#include <cstring>
#include <new>
#include <utility>

#if defined(__AVX512F__) || (defined(__AVX2__) && defined(__FMA__))
#include <immintrin.h>
#endif
#if defined(__AVX512F__)
#define EMBERT_SGEMM_AVX512 1
#elif defined(__AVX2__) && defined(__FMA__)
#define EMBERT_SGEMM_AVX2 1
#endif

namespace embert::model {
namespace {

// the deepest k-block: a 64-wide panel block of 768 k (192 KB) and the rows' X slab stay
// in L2 across the row tiles and panels (measured best of 64..1024 on Zen 5)
constexpr int kMaxKc = 768;
// rows per tile
constexpr int kMr = 6;
constexpr int kLanes = 16;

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
  int pf_every;       // ... every pf_every k (the AVX-512 kernel only)
};

// The panel block a product uses after (panel p, k-block k0): its start and size in
// floats (0 at the end: nothing to prefetch). Prefetching it while the row tiles run
// keeps weights that come from DRAM off the critical path.
std::pair<const float*, size_t> NextBlock(const SgemmWeight& w, int p, int p0, int p1, int k0, int kc) {
  const size_t width = static_cast<size_t>(w.PanelWidth(p + 1 < p1 ? p + 1 : p0));
  if (p + 1 < p1)
    return {w.panel(p + 1) + static_cast<size_t>(k0) * width,
            static_cast<size_t>(std::min(kc, w.in() - k0)) * width};
  if (k0 + kc < w.in())
    return {w.panel(p0) + static_cast<size_t>(k0 + kc) * width,
            static_cast<size_t>(std::min(kc, w.in() - k0 - kc)) * width};
  return {nullptr, 0};
}

// columns [16j, 16j + 16) of a row of width `valid`: how many are real
inline int Lanes(int valid, int j) { return std::clamp(valid - j * kLanes, 0, kLanes); }

template <int MR, int NV>
void PortableTile(const Tile& t) {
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

#if defined(EMBERT_SGEMM_AVX512)
inline __mmask16 Mask(int lanes) { return static_cast<__mmask16>((1u << lanes) - 1u); }

template <int MR, int NV>
void Avx512Tile(const Tile& t) {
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
#endif

#if defined(EMBERT_SGEMM_AVX2)
// lanes [0, n) of an AVX2 mask, from a table (a constant kept in a register for the mask
// would be one register too many for the 6 x 16 tile)
alignas(64) constexpr int kMaskTable[16] = {-1, -1, -1, -1, -1, -1, -1, -1, 0, 0, 0, 0, 0, 0, 0, 0};
inline __m256i Mask8(int n) {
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
__attribute__((always_inline)) inline Avx2Acc<MR, NH> Avx2Loop(Avx2Acc<MR, NH> a, const float* x, size_t ldx,
                                                               const float* w, size_t width, int kc,
                                                               const char* pf, int pf_every, int next_pf) {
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
void Avx2Groups(const Tile& t, int g0, bool prefetch) {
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
void Avx2Tile(const Tile& t) {
  constexpr int G = std::clamp(6 / MR, 1, NV);
  constexpr int kFull = NV / G, kRest = NV % G;
  for (int c = 0; c < kFull; ++c) Avx2Groups<MR, G>(t, c * G, c == 0);
  if constexpr (kRest > 0) Avx2Groups<MR, kRest>(t, kFull * G, kFull == 0);
}
#endif

using TileFn = void (*)(const Tile&);

template <int MR, int NV>
struct PortableK {
  static void Run(const Tile& t) { PortableTile<MR, NV>(t); }
};
#if defined(EMBERT_SGEMM_AVX512)
template <int MR, int NV>
struct BestK {
  static void Run(const Tile& t) { Avx512Tile<MR, NV>(t); }
};
#elif defined(EMBERT_SGEMM_AVX2)
template <int MR, int NV>
struct BestK {
  static void Run(const Tile& t) { Avx2Tile<MR, NV>(t); }
};
#endif

// fns[MR - 1][NV - 1]
template <template <int, int> class K>
struct Table {
  TileFn fns[kMr][4] = {
      {K<1, 1>::Run, K<1, 2>::Run, K<1, 3>::Run, K<1, 4>::Run},
      {K<2, 1>::Run, K<2, 2>::Run, K<2, 3>::Run, K<2, 4>::Run},
      {K<3, 1>::Run, K<3, 2>::Run, K<3, 3>::Run, K<3, 4>::Run},
      {K<4, 1>::Run, K<4, 2>::Run, K<4, 3>::Run, K<4, 4>::Run},
      {K<5, 1>::Run, K<5, 2>::Run, K<5, 3>::Run, K<5, 4>::Run},
      {K<6, 1>::Run, K<6, 2>::Run, K<6, 3>::Run, K<6, 4>::Run},
  };
};

const Table<PortableK> kPortable;
#if defined(EMBERT_SGEMM_AVX512) || defined(EMBERT_SGEMM_AVX2)
const Table<BestK> kBest;
#else
const Table<PortableK>& kBest = kPortable;
#endif

}  // namespace

float* SgemmWeight::Aligned64::allocate(size_t n) {
  return static_cast<float*>(::operator new[](n * sizeof(float), std::align_val_t(64)));
}

void SgemmWeight::Aligned64::deallocate(float* p, size_t /*n*/) {
  ::operator delete[](p, std::align_val_t(64));
}

int SgemmWeight::PanelWidth(int p) const {
  const int left = out_ - p * kSgemmPanel;
  return left >= kSgemmPanel ? kSgemmPanel : (left + kLanes - 1) / kLanes * kLanes;
}

SgemmWeight SgemmWeight::PackStacked(const std::vector<const float*>& ws, const std::vector<int>& outs,
                                     int in) {
  SgemmWeight p;
  for (int o : outs) p.out_ += std::max(o, 0);
  p.in_ = std::max(in, 0);
  if (p.out_ == 0 || p.in_ == 0) return p;
  const int panels = p.panels();
  p.data_.assign(static_cast<size_t>(panels - 1) * kSgemmPanel * p.in_ +
                     static_cast<size_t>(p.PanelWidth(panels - 1)) * p.in_,
                 0.0f);
  // output row o of the stack -> its weight row
  int o = 0;
  for (size_t s = 0; s < ws.size(); ++s) {
    for (int r = 0; r < outs[s]; ++r, ++o) {
      const float* src = ws[s] + static_cast<size_t>(r) * p.in_;
      const int panel = o / kSgemmPanel, col = o % kSgemmPanel;
      const size_t width = static_cast<size_t>(p.PanelWidth(panel));
      float* dst = p.data_.data() + static_cast<size_t>(panel) * kSgemmPanel * p.in_ + col;
      for (int k = 0; k < p.in_; ++k) dst[static_cast<size_t>(k) * width] = src[k];
    }
  }
  return p;
}

void SgemmPanels(int rows, const float* x, size_t ldx, const SgemmWeight& w, const float* bias, float* y,
                 size_t ldy, int p0, int p1, SgemmKernel kernel) {
  p0 = std::max(p0, 0);
  p1 = std::min(p1, w.panels());
  if (rows <= 0 || p0 >= p1) return;
  const int in = w.in(), out = w.out();
  if (in == 0) {
    // no products: the bias alone
    for (int r = 0; r < rows; ++r) {
      float* yr = y + static_cast<size_t>(r) * ldy;
      const int c0 = p0 * kSgemmPanel, c1 = std::min(out, p1 * kSgemmPanel);
      for (int c = c0; c < c1; ++c) yr[c] = bias != nullptr ? bias[c] : 0.0f;
    }
    return;
  }
  const TileFn(*fns)[4] = kernel == SgemmKernel::kPortable ? kPortable.fns : kBest.fns;
  // k-blocks of equal depth; each X slab [rows, kc] is used by every panel before the next
  const int blocks = (in + kMaxKc - 1) / kMaxKc, kc = (in + blocks - 1) / blocks;
  for (int k0 = 0; k0 < in; k0 += kc) {
    for (int p = p0; p < p1; ++p) {
      Tile t;
      t.width = w.PanelWidth(p);
      t.valid = std::min(kSgemmPanel, out - p * kSgemmPanel);
      t.ldx = ldx;
      t.ldy = ldy;
      t.bias = bias != nullptr ? bias + p * kSgemmPanel : nullptr;
      t.kc = std::min(kc, in - k0);
      t.first = k0 == 0;
      t.w = w.panel(p) + static_cast<size_t>(k0) * static_cast<size_t>(t.width);
      const int nv = t.width / kLanes;
      // the next block, in equal shares of cache lines across the row tiles
      const auto [next, next_floats] = NextBlock(w, p, p0, p1, k0, kc);
      const int tiles = (rows + kMr - 1) / kMr;
      const size_t share =
          (next_floats * sizeof(float) / 64 + static_cast<size_t>(tiles) - 1) / static_cast<size_t>(tiles);
      t.pf_every = std::max(1, t.kc / static_cast<int>(std::max<size_t>(share, 1)));
      for (int r0 = 0, tile = 0; r0 < rows; r0 += kMr, ++tile) {
        const int mr = std::min(kMr, rows - r0);
        t.pf = next != nullptr ? reinterpret_cast<const char*>(next) + static_cast<size_t>(tile) * share * 64
                               : reinterpret_cast<const char*>(t.w);
        t.x = x + static_cast<size_t>(r0) * ldx + static_cast<size_t>(k0);
        t.y = y + static_cast<size_t>(r0) * ldy + static_cast<size_t>(p) * kSgemmPanel;
        fns[mr - 1][nv - 1](t);
      }
    }
  }
}

const char* SgemmKernelName() {
#if defined(EMBERT_SGEMM_AVX512)
  return "avx512";
#elif defined(EMBERT_SGEMM_AVX2)
  return "avx2";
#else
  return "portable";
#endif
}

}  // namespace embert::model
