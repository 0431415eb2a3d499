#include "gemm.h"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstring>

#include "Eigen/Core"
#include "embert/model/gemm_kernel.h"
#include "embert/model/model.h"
#include "gemm_eigen.h"

namespace embert::model {
namespace {

std::atomic<int> g_threads{1};

// a 64-byte aligned span of n floats inside *buf (Eigen stores packed panels with aligned stores)
float* Aligned(std::vector<float>* buf, size_t n) {
  if (buf->size() < n + 16) buf->resize(n + 16);
  const auto p = reinterpret_cast<uintptr_t>(buf->data());
  return buf->data() + ((64 - p % 64) % 64) / sizeof(float);
}

// Eigen's products built for the active GEMM kernel's instruction set
const eigen_gemm::Products& ActiveProducts() {
  switch (ActiveGemmKernel()) {
    case GemmKernel::kAvx512:
      if (GemmKernelAvailable(GemmKernel::kAvx512) && eigen_gemm::Avx512Products() != nullptr) {
        return *eigen_gemm::Avx512Products();
      }
      break;
    case GemmKernel::kAvx2:
      if (GemmKernelAvailable(GemmKernel::kAvx2) && eigen_gemm::Avx2Products() != nullptr) {
        return *eigen_gemm::Avx2Products();
      }
      break;
    case GemmKernel::kGeneric:
      break;
  }
  return eigen_gemm::GenericProducts();
}

void Product(eigen_gemm::ProductFn fn, const eigen_gemm::Products& p, int m, int n, int k, const float* a,
             int lda, const float* b, int ldb, float* c, int ldc, float alpha, GemmScratch* s) {
  if (m <= 0 || n <= 0 || k <= 0) return;
  size_t size_a = 0, size_b = 0;
  p.blocking(m, n, k, &size_a, &size_b);
  fn(m, n, k, a, lda, b, ldb, c, ldc, alpha, Aligned(&s->block_a, size_a), Aligned(&s->block_b, size_b));
}

}  // namespace

void ReserveGemm(int m, int n, int k, GemmScratch* s) {
  if (m <= 0 || n <= 0 || k <= 0) return;
  // for every kernel this CPU runs, so that a forced change of kernel does not allocate;
  // headroom: a slightly different shape may block a little larger
  size_t a = 0, b = 0;
  for (const eigen_gemm::Products* p :
       {&eigen_gemm::GenericProducts(),
        GemmKernelAvailable(GemmKernel::kAvx2) ? eigen_gemm::Avx2Products() : nullptr,
        GemmKernelAvailable(GemmKernel::kAvx512) ? eigen_gemm::Avx512Products() : nullptr}) {
    if (p == nullptr) continue;
    size_t pa = 0, pb = 0;
    p->blocking(m, n, k, &pa, &pb);
    a = std::max(a, pa + pa / 4 + 16);
    b = std::max(b, pb + pb / 4 + 16);
  }
  if (s->block_a.size() < a) s->block_a.resize(a);
  if (s->block_b.size() < b) s->block_b.resize(b);
}

void GemmContext::EnsureThreads(int n) {
  if (static_cast<int>(threads.size()) < n) threads.resize(static_cast<size_t>(n));
}

void GemmNT(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc,
            float alpha, GemmScratch* s) {
  const eigen_gemm::Products& p = ActiveProducts();
  Product(p.nt, p, m, n, k, a, lda, b, ldb, c, ldc, alpha, s);
}

void GemmNN(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc,
            float alpha, GemmScratch* s) {
  const eigen_gemm::Products& p = ActiveProducts();
  Product(p.nn, p, m, n, k, a, lda, b, ldb, c, ldc, alpha, s);
}

int ModelThreads() { return g_threads.load(std::memory_order_relaxed); }

void SetModelThreads(int threads) {
  threads = std::max(1, threads);
  g_threads.store(threads, std::memory_order_relaxed);
  omp_set_num_threads(threads);
  Eigen::setNbThreads(1);
}

}  // namespace embert::model
