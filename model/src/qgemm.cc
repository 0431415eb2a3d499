// The int8 product of qgemm.h: the kernel choice, weight quantisation and packing, and the
// loop over panels and row tiles that calls the chosen kernel's tiles (qgemm_tiles.h).
#include "qgemm.h"

#include <algorithm>

#include "qgemm_tiles.h"

namespace embert::model {
namespace {

using qgemm::kLanes;
using qgemm::kMr;
static_assert(kQgemmPanel == qgemm::kMaxGroups * kLanes, "a panel is the widest tile");

// whether the CPU and OS run the kernel's instructions
bool CpuRuns(Int8Kernel kernel) {
#if defined(__x86_64__)
  switch (kernel) {
    case Int8Kernel::kAvx512Vnni:
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
             __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512vnni");
    case Int8Kernel::kAvx2:
      return __builtin_cpu_supports("avx2");
    case Int8Kernel::kGeneric:
      return true;
  }
  return false;
#else
  return kernel == Int8Kernel::kGeneric;
#endif
}

// the kernel's tiles if it is available, else the generic ones
const qgemm::Kernel& KernelOf(Int8Kernel kernel) {
  if (CpuRuns(kernel)) {
    const qgemm::Kernel* k = kernel == Int8Kernel::kAvx512Vnni ? qgemm::Avx512VnniKernel()
                             : kernel == Int8Kernel::kAvx2     ? qgemm::Avx2Kernel()
                                                               : &qgemm::GenericKernel();
    if (k != nullptr) return *k;
  }
  return qgemm::GenericKernel();
}

// the layout QuantizeRows and QgemmPanels actually use for `kernel`
Int8Kernel Effective(Int8Kernel kernel) {
  return Int8KernelAvailable(kernel) ? kernel : Int8Kernel::kGeneric;
}

}  // namespace

const char* Int8KernelName(Int8Kernel kernel) {
  switch (kernel) {
    case Int8Kernel::kGeneric:
      return "generic";
    case Int8Kernel::kAvx2:
      return "avx2";
    case Int8Kernel::kAvx512Vnni:
      return "avx512-vnni";
  }
  return "unknown";
}

bool Int8KernelAvailable(Int8Kernel kernel) {
  if (!CpuRuns(kernel)) return false;
  switch (kernel) {
    case Int8Kernel::kAvx512Vnni:
      return qgemm::Avx512VnniKernel() != nullptr;
    case Int8Kernel::kAvx2:
      return qgemm::Avx2Kernel() != nullptr;
    case Int8Kernel::kGeneric:
      return true;
  }
  return false;
}

Int8Kernel Int8KernelFor(GemmKernel kernel) {
  if (!GemmKernelAvailable(kernel)) return Int8Kernel::kGeneric;
  switch (kernel) {
    case GemmKernel::kAvx512:
      if (Int8KernelAvailable(Int8Kernel::kAvx512Vnni)) return Int8Kernel::kAvx512Vnni;
      [[fallthrough]];
    case GemmKernel::kAvx2:
      if (Int8KernelAvailable(Int8Kernel::kAvx2)) return Int8Kernel::kAvx2;
      [[fallthrough]];
    case GemmKernel::kGeneric:
      break;
  }
  return Int8Kernel::kGeneric;
}

void QuantizeWeightRows(const float* w, int out, int in, int8_t* q, float* scale) {
  std::vector<uint8_t> row(QuantizedRowBytes(in));
  for (int o = 0; o < out; ++o) {
    // the generic quantiser: the same codes as every kernel's
    qgemm::GenericKernel().quantize(w + static_cast<size_t>(o) * in, in, static_cast<int>(row.size()),
                                    row.data(), scale + o);
    for (int k = 0; k < in; ++k) q[static_cast<size_t>(o) * in + k] = static_cast<int8_t>(row[k]);
  }
}

int QWeight::PanelWidth(int p) const {
  const int left = out_ - p * kQgemmPanel;
  return left >= kQgemmPanel ? kQgemmPanel : (left + kLanes - 1) / kLanes * kLanes;
}

QWeight QWeight::PackStacked(const std::vector<const int8_t*>& qs, const std::vector<const float*>& scales,
                             const std::vector<int>& outs, int in) {
  QWeight p;
  for (int o : outs) p.out_ += std::max(o, 0);
  p.in_ = std::max(in, 0);
  const int panels = p.panels(), quads = p.quads();
  p.scale_.assign(static_cast<size_t>(panels) * kQgemmPanel, 0.0f);
  p.shift_sum_.assign(static_cast<size_t>(panels) * kQgemmPanel, 0);
  if (p.out_ == 0) return p;
  // panels are a multiple of 64 bytes: quads x (16 j) x 4
  const size_t bytes = static_cast<size_t>(panels - 1) * kQgemmPanel * 4 * quads +
                       static_cast<size_t>(p.PanelWidth(panels - 1)) * 4 * quads;
  p.data_.assign(bytes / 64 + 1, Line{});
  auto* base = reinterpret_cast<int8_t*>(p.data_.data());
  int o = 0;
  for (size_t s = 0; s < qs.size(); ++s) {
    for (int r = 0; r < outs[s]; ++r, ++o) {
      const int8_t* src = qs[s] + static_cast<size_t>(r) * p.in_;
      const int panel = o / kQgemmPanel, col = o % kQgemmPanel;
      const size_t width = static_cast<size_t>(p.PanelWidth(panel));
      int8_t* dst =
          base + static_cast<size_t>(panel) * kQgemmPanel * 4 * quads + static_cast<size_t>(col) * 4;
      int32_t sum = 0;
      for (int k = 0; k < p.in_; ++k) {
        dst[static_cast<size_t>(k / 4) * width * 4 + k % 4] = src[k];
        sum += src[k];
      }
      p.scale_[static_cast<size_t>(o)] = scales[s][r];
      p.shift_sum_[static_cast<size_t>(o)] = 128 * sum;
    }
  }
  return p;
}

void QuantizeRows(int rows, const float* x, size_t ldx, int in, uint8_t* q, size_t ldq, float* scale,
                  Int8Kernel kernel) {
  const qgemm::Kernel& k = KernelOf(Effective(kernel));
  const int padded = static_cast<int>(QuantizedRowBytes(in));
  for (int r = 0; r < rows; ++r) {
    k.quantize(x + static_cast<size_t>(r) * ldx, in, padded, q + static_cast<size_t>(r) * ldq, scale + r);
  }
}

void QgemmPanels(int rows, const uint8_t* q, size_t ldq, const float* xscale, const QWeight& w,
                 const float* bias, float* y, size_t ldy, int p0, int p1, Int8Kernel kernel) {
  p0 = std::max(p0, 0);
  p1 = std::min(p1, w.panels());
  if (rows <= 0 || p0 >= p1) return;
  const qgemm::Kernel& k = KernelOf(Effective(kernel));
  for (int p = p0; p < p1; ++p) {
    qgemm::Tile t;
    t.width = w.PanelWidth(p);
    t.valid = std::min(kQgemmPanel, w.out() - p * kQgemmPanel);
    t.quads = w.quads();
    t.w = w.panel(p);
    t.wscale = w.scales() + p * kQgemmPanel;
    t.shift = w.shift_sums() + p * kQgemmPanel;
    t.bias = bias != nullptr ? bias + p * kQgemmPanel : nullptr;
    t.ldx = ldq;
    t.ldy = ldy;
    const int nv = t.width / kLanes;
    for (int r0 = 0; r0 < rows; r0 += kMr) {
      const int mr = std::min(kMr, rows - r0);
      t.x = q + static_cast<size_t>(r0) * ldq;
      t.xscale = xscale + r0;
      t.y = y + static_cast<size_t>(r0) * ldy + static_cast<size_t>(p) * kQgemmPanel;
      k.fns[mr - 1][nv - 1](t);
    }
  }
}

}  // namespace embert::model
