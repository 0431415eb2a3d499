#include "gemm.h"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstring>

#include "Eigen/Core"
#include "embert/model/model.h"

namespace embert::model {
namespace {

using Eigen::Index;
namespace ei = Eigen::internal;

std::atomic<int> g_threads{1};

// a 64-byte aligned span of n floats inside *buf (Eigen stores packed panels with aligned stores)
float* Aligned(std::vector<float>* buf, size_t n) {
  if (buf->size() < n + 16) buf->resize(n + 16);
  const auto p = reinterpret_cast<uintptr_t>(buf->data());
  return buf->data() + ((64 - p % 64) % 64) / sizeof(float);
}

// level3_blocking whose panels live in a GemmScratch
class ScratchBlocking : public ei::level3_blocking<float, float> {
 public:
  ScratchBlocking(Index m, Index n, Index k, GemmScratch* s) {
    m_mc = m;
    m_nc = n;
    m_kc = k;
    ei::computeProductBlockingSizes<float, float, 1, Index>(m_kc, m_mc, m_nc, 1);
    const size_t size_a = static_cast<size_t>(m_kc * std::min(m, m_mc));
    const size_t size_b = static_cast<size_t>(m_kc * std::min(n, m_nc));
    m_blockA = Aligned(&s->block_a, size_a);
    m_blockB = Aligned(&s->block_b, size_b);
  }
};

// col-major view: C^T[n, m] += op(B)[n, k] * A^T[k, m]
template <int LhsOrder>
void Run(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc, float alpha,
         GemmScratch* s) {
  if (m <= 0 || n <= 0 || k <= 0) return;
  ScratchBlocking blocking(n, m, k, s);
  ei::general_matrix_matrix_product<Index, float, LhsOrder, false, float, Eigen::ColMajor, false, Eigen::ColMajor,
                                    1>::run(n, m, k, b, ldb, a, lda, c, 1, ldc, alpha, blocking, nullptr);
}

}  // namespace

void ReserveGemm(int m, int n, int k, GemmScratch* s) {
  if (m <= 0 || n <= 0 || k <= 0) return;
  // the col-major product of Run has n rows and m columns
  GemmScratch probe;
  ScratchBlocking blocking(n, m, k, &probe);
  // headroom: a slightly different shape may block a little larger
  const size_t a = probe.block_a.size() + probe.block_a.size() / 4;
  const size_t b = probe.block_b.size() + probe.block_b.size() / 4;
  if (s->block_a.size() < a) s->block_a.resize(a);
  if (s->block_b.size() < b) s->block_b.resize(b);
}

void GemmContext::EnsureThreads(int n) {
  if (static_cast<int>(threads.size()) < n) threads.resize(static_cast<size_t>(n));
}

void GemmNT(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc, float alpha,
            GemmScratch* s) {
  Run<Eigen::RowMajor>(m, n, k, a, lda, b, ldb, c, ldc, alpha, s);
}

void GemmNN(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc, float alpha,
            GemmScratch* s) {
  Run<Eigen::ColMajor>(m, n, k, a, lda, b, ldb, c, ldc, alpha, s);
}

int ModelThreads() { return g_threads.load(std::memory_order_relaxed); }

void SetModelThreads(int threads) {
  threads = std::max(1, threads);
  g_threads.store(threads, std::memory_order_relaxed);
  omp_set_num_threads(threads);
  Eigen::setNbThreads(1);
}

}  // namespace embert::model
