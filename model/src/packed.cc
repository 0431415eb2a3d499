// Pre-packed weights and the threaded Linear on them (the sgemm kernel, sgemm.h, or the
// int8 kernel, qgemm.h).
#include <omp.h>

#include <algorithm>

#include "gemm.h"
#include "sgemm.h"

namespace embert::model {

PackedWeight PackedWeight::Pack(const float* w, int out, int in) { return PackStacked({w}, {out}, in); }

PackedWeight PackedWeight::PackStacked(const std::vector<const float*>& ws, const std::vector<int>& outs,
                                       int in) {
  PackedWeight p;
  p.w_ = SgemmWeight::PackStacked(ws, outs, in);
  return p;
}

PackedWeight PackedWeight::PackInt8Stacked(const std::vector<const int8_t*>& qs,
                                           const std::vector<const float*>& scales,
                                           const std::vector<int>& outs, int in) {
  PackedWeight p;
  p.int8_ = true;
  p.q_ = QWeight::PackStacked(qs, scales, outs, in);
  return p;
}

namespace {

// threads for a product of `panels` column panels: one below 2 MFLOP
int ProductThreads(int rows, const PackedWeight& w, int panels) {
  const long flops = 2L * rows * w.out() * w.in();
  return flops < 2'000'000 ? 1 : std::max(1, std::min(ModelThreads(), panels));
}

// the int8 Linear: X's rows quantised (split across the threads), then the panels
void LinearInt8(int rows, const float* x, size_t ldx, const PackedWeight& pw, const float* bias, float* y,
                size_t ldy, GemmContext* ctx) {
  const QWeight& w = pw.qgemm();
  const size_t ldq = QuantizedRowBytes(w.in());
  // reserved by ReserveLinear; grows here only for a caller that did not reserve
  if (ctx->qx.size() < static_cast<size_t>(rows) * ldq) ctx->qx.resize(static_cast<size_t>(rows) * ldq);
  if (ctx->qscale.size() < static_cast<size_t>(rows)) ctx->qscale.resize(static_cast<size_t>(rows));
  uint8_t* q = ctx->qx.data();
  float* scale = ctx->qscale.data();
  // one kernel for both halves: the quantised layout is the kernel's
  const Int8Kernel kernel = Int8KernelFor(ActiveGemmKernel());
  const int panels = w.panels();
  const int threads = ProductThreads(rows, pw, panels);
  if (threads <= 1) {
    QuantizeRows(rows, x, ldx, w.in(), q, ldq, scale, kernel);
    QgemmPanels(rows, q, ldq, scale, w, bias, y, ldy, 0, panels, kernel);
    return;
  }
#pragma omp parallel num_threads(threads)
  {
    const int t = omp_get_thread_num(), nt = omp_get_num_threads();
    const int r0 = rows * t / nt, r1 = rows * (t + 1) / nt;
    QuantizeRows(r1 - r0, x + static_cast<size_t>(r0) * ldx, ldx, w.in(), q + static_cast<size_t>(r0) * ldq,
                 ldq, scale + r0, kernel);
#pragma omp barrier
    QgemmPanels(rows, q, ldq, scale, w, bias, y, ldy, panels * t / nt, panels * (t + 1) / nt, kernel);
  }
}

}  // namespace

void ReserveLinear(int rows, const PackedWeight& w, GemmContext* ctx) {
  ctx->EnsureThreads(ModelThreads());
  if (!w.int8() || rows <= 0) return;
  const size_t need = static_cast<size_t>(rows) * QuantizedRowBytes(w.in());
  if (ctx->qx.size() < need) ctx->qx.resize(need);
  if (ctx->qscale.size() < static_cast<size_t>(rows)) ctx->qscale.resize(static_cast<size_t>(rows));
}

void Linear(int rows, const float* x, int ldx, const PackedWeight& w, const float* bias, float* y, int ldy,
            GemmContext* ctx) {
  if (rows <= 0) return;
  const size_t lx = static_cast<size_t>(ldx), ly = static_cast<size_t>(ldy);
  if (w.int8()) {
    LinearInt8(rows, x, lx, w, bias, y, ly, ctx);
    return;
  }
  const SgemmWeight& sw = w.sgemm();
  const int panels = sw.panels();
  const int threads = ProductThreads(rows, w, panels);
  if (threads <= 1) {
    Sgemm(rows, x, lx, sw, bias, y, ly);
    return;
  }
  // [rows, in] x [in, out] -> [rows, out], out-column panels split across the threads
#pragma omp parallel num_threads(threads)
  {
    const int t = omp_get_thread_num(), nt = omp_get_num_threads();
    SgemmPanels(rows, x, lx, sw, bias, y, ly, panels * t / nt, panels * (t + 1) / nt);
  }
}

}  // namespace embert::model
