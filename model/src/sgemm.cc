// The packed-weight product of sgemm.h: packing, and the loop over k-blocks, panels and
// row tiles that calls the chosen kernel's tiles (sgemm_tiles.h).
#include "sgemm.h"

#include <algorithm>
#include <new>
#include <utility>

#include "sgemm_tiles.h"

namespace embert::model {
namespace {

using sgemm::kLanes;
using sgemm::kMr;

// the deepest k-block: a 64-wide panel block of 768 k (192 KB) and the rows' X slab stay
// in L2 across the row tiles and panels (measured best of 64..1024 on Zen 5)
constexpr int kMaxKc = 768;
static_assert(kSgemmPanel == sgemm::kMaxGroups * kLanes, "a panel is the widest tile");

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
                 size_t ldy, int p0, int p1, GemmKernel kernel) {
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
  const sgemm::TileTable* table = sgemm::TilesOf(kernel);
  if (table == nullptr) table = &sgemm::GenericTiles();
  // k-blocks of equal depth; each X slab [rows, kc] is used by every panel before the next
  const int blocks = (in + kMaxKc - 1) / kMaxKc, kc = (in + blocks - 1) / blocks;
  for (int k0 = 0; k0 < in; k0 += kc) {
    for (int p = p0; p < p1; ++p) {
      sgemm::Tile t;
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
        table->fns[mr - 1][nv - 1](t);
      }
    }
  }
}

}  // namespace embert::model
