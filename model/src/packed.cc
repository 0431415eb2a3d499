// Pre-packed weights and the threaded Linear on them (Eigen GEBP kernels).
#include <omp.h>

#include <algorithm>
#include <cstdint>
#include <cstring>

#include "Eigen/Core"
#include "gemm.h"

namespace embert::model {
namespace {

using Eigen::Index;
namespace ei = Eigen::internal;
using Traits = ei::gebp_traits<float, float>;
using LhsMapper = ei::const_blas_data_mapper<float, Index, Eigen::RowMajor>;
using RhsMapper = ei::const_blas_data_mapper<float, Index, Eigen::ColMajor>;
using ResMapper = ei::blas_data_mapper<float, Index, Eigen::ColMajor, Eigen::Unaligned, 1>;

// columns of X^T packed per call: bounds the per-thread scratch
constexpr int kMaxNc = 512;
// the rows a step typically multiplies: 1 + 90 visual rows
constexpr int kTypicalRows = 91;

float* AlignedScratch(std::vector<float>* buf, size_t n) {
  if (buf->size() < n + 16) buf->resize(n + 16);
  const auto p = reinterpret_cast<uintptr_t>(buf->data());
  return buf->data() + ((64 - p % 64) % 64) / sizeof(float);
}

}  // namespace

PackedWeight PackedWeight::Pack(const float* w, int out, int in) { return PackStacked({w}, {out}, in); }

PackedWeight PackedWeight::PackStacked(const std::vector<const float*>& ws, const std::vector<int>& outs, int in) {
  PackedWeight p;
  int out = 0;
  for (int o : outs) out += o;
  // the stacked weight as one row-major matrix
  std::vector<float> dense(static_cast<size_t>(out) * in);
  size_t at = 0;
  for (size_t i = 0; i < ws.size(); ++i) {
    std::memcpy(dense.data() + at, ws[i], sizeof(float) * static_cast<size_t>(outs[i]) * in);
    at += static_cast<size_t>(outs[i]) * in;
  }
  p.out_ = out;
  p.in_ = in;
  // Eigen's blocking for this weight against a typical step's rows
  Index kc = in, mc = out, nc = kTypicalRows;
  ei::computeProductBlockingSizes<float, float, 1, Index>(kc, mc, nc, 1);
  p.kc_ = static_cast<int>(kc);
  // at least 4 row blocks so that the threads can share the weight
  const Index quarter = std::max<Index>(Traits::mr, (out / 4 + Traits::mr - 1) / Traits::mr * Traits::mr);
  p.mc_ = static_cast<int>(std::max<Index>(std::min<Index>({mc, static_cast<Index>(out), quarter}), 1));
  p.k_blocks_ = (in + p.kc_ - 1) / p.kc_;
  const int i_blocks = (out + p.mc_ - 1) / p.mc_;
  size_t total = 0;
  for (int ib = 0; ib < i_blocks; ++ib) {
    for (int kb = 0; kb < p.k_blocks_; ++kb) {
      p.offsets_.push_back(total);
      const size_t n = static_cast<size_t>(std::min(p.mc_, out - ib * p.mc_)) * std::min(p.kc_, in - kb * p.kc_);
      total += (n + 15) / 16 * 16;  // 64-byte aligned panels
    }
  }
  p.data_.resize(total + 16);
  const auto base = reinterpret_cast<uintptr_t>(p.data_.data());
  p.align_ = ((64 - base % 64) % 64) / sizeof(float);
  LhsMapper lhs(dense.data(), in);
  ei::gemm_pack_lhs<float, Index, LhsMapper, Traits::mr, Traits::LhsProgress, Traits::LhsPacket4Packing,
                    Eigen::RowMajor>
      pack;
  for (int ib = 0; ib < i_blocks; ++ib) {
    for (int kb = 0; kb < p.k_blocks_; ++kb) {
      const int i2 = ib * p.mc_, k2 = kb * p.kc_;
      float* dst = p.data_.data() + p.align_ + p.offsets_[static_cast<size_t>(ib * p.k_blocks_ + kb)];
      pack(dst, lhs.getSubMapper(i2, k2), std::min(p.kc_, in - k2), std::min(p.mc_, out - i2));
    }
  }
  return p;
}

const float* PackedWeight::block(int i_block, int k_block) const {
  return data_.data() + align_ + offsets_[static_cast<size_t>(i_block * k_blocks_ + k_block)];
}

void ReserveLinear(int rows, const PackedWeight& w, GemmContext* ctx) {
  const size_t need = static_cast<size_t>(w.kc()) * std::min(rows, kMaxNc);
  for (GemmScratch& s : ctx->threads) AlignedScratch(&s.block_b, need);
}

void Linear(int rows, const float* x, int ldx, const PackedWeight& w, const float* bias, float* y, int ldy,
            GemmContext* ctx) {
  const int out = w.out(), in = w.in();
  for (int r = 0; r < rows; ++r) {
    float* yr = y + static_cast<size_t>(r) * ldy;
    if (bias != nullptr) {
      std::memcpy(yr, bias, sizeof(float) * static_cast<size_t>(out));
    } else {
      std::memset(yr, 0, sizeof(float) * static_cast<size_t>(out));
    }
  }
  if (rows <= 0) return;
  const int i_blocks = (out + w.mc() - 1) / w.mc();
  const long flops = 2L * rows * out * in;
  int threads = std::min(ModelThreads(), i_blocks);
  if (flops < 2'000'000) threads = 1;
  ctx->EnsureThreads(threads);
  // Y^T[out, rows] (col-major, stride ldy) += W[out, in] * X^T[in, rows]
  auto run = [&](int t, int nt) {
    GemmScratch& s = ctx->threads[static_cast<size_t>(t)];
    const int b0 = i_blocks * t / nt, b1 = i_blocks * (t + 1) / nt;
    if (b0 == b1) return;
    RhsMapper rhs(x, ldx);
    ResMapper res(y, ldy);
    ei::gemm_pack_rhs<float, Index, RhsMapper, Traits::nr, Eigen::ColMajor> pack_rhs;
    ei::gebp_kernel<float, float, Index, ResMapper, Traits::mr, Traits::nr, false, false> gebp;
    float* block_b = AlignedScratch(&s.block_b, static_cast<size_t>(w.kc()) * std::min(rows, kMaxNc));
    for (int j2 = 0; j2 < rows; j2 += kMaxNc) {
      const int nc = std::min(kMaxNc, rows - j2);
      for (int k2 = 0, kb = 0; k2 < in; k2 += w.kc(), ++kb) {
        const int kc = std::min(w.kc(), in - k2);
        pack_rhs(block_b, rhs.getSubMapper(k2, j2), kc, nc);
        for (int ib = b0; ib < b1; ++ib) {
          const int i2 = ib * w.mc();
          const int mc = std::min(w.mc(), out - i2);
          gebp(res.getSubMapper(i2, j2), w.block(ib, kb), block_b, mc, kc, nc, 1.0f);
        }
      }
    }
  };
  if (threads == 1) {
    run(0, 1);
    return;
  }
#pragma omp parallel num_threads(threads)
  run(omp_get_thread_num(), omp_get_num_threads());
}

}  // namespace embert::model
