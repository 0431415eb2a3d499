// The row kernels are compiled three times (target_clones: AVX-512, AVX2 and the build's
// base ISA) and the loader picks one per CPU on first call, so that a portable build keeps
// the vector width of the machine it runs on. Their loops are plain float code the
// compiler vectorises in each clone.
#include "ops.h"

#include "gemm.h"

#include <cmath>
#include <cstddef>

#if defined(__x86_64__) && defined(__ELF__) && !defined(__clang__)
#define EMBERT_ROW_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define EMBERT_ROW_CLONES
#endif

namespace embert::model {
namespace {

EMBERT_ROW_CLONES void AddLayerNormRow(int n, float* xr, const float* ar, const float* gamma,
                                       const float* beta, float eps) {
  if (ar != nullptr) {
    for (int i = 0; i < n; ++i) xr[i] += ar[i];
  }
  double mean = 0;
  for (int i = 0; i < n; ++i) mean += xr[i];
  mean /= n;
  double var = 0;
  for (int i = 0; i < n; ++i) {
    const double d = xr[i] - mean;
    var += d * d;
  }
  var /= n;
  const float inv = static_cast<float>(1.0 / std::sqrt(var + eps));
  const float m = static_cast<float>(mean);
  for (int i = 0; i < n; ++i) xr[i] = (xr[i] - m) * inv * gamma[i] + beta[i];
}

EMBERT_ROW_CLONES void GeluRow(float* x, int n) {
  for (int i = 0; i < n; ++i) {
    const float v = x[i];
    const float z = std::fabs(v) * 0.70710678118654752f;
    const float t = 1.0f / (1.0f + 0.3275911f * z);
    const float poly =
        t *
        (0.254829592f + t * (-0.284496736f + t * (1.421413741f + t * (-1.453152027f + t * 1.061405429f))));
    const float e = 1.0f - poly * FastExpNonPositive(-z * z);
    x[i] = 0.5f * v * (1.0f + (v < 0 ? -e : e));
  }
}

EMBERT_ROW_CLONES void SoftmaxRow(float* xr, int n) {
  float mx = -INFINITY;
  for (int i = 0; i < n; ++i) mx = xr[i] > mx ? xr[i] : mx;
  float sum = 0;
  for (int i = 0; i < n; ++i) xr[i] = FastExpNonPositive(xr[i] - mx);
  for (int i = 0; i < n; ++i) sum += xr[i];
  const float inv = 1.0f / sum;
  for (int i = 0; i < n; ++i) xr[i] *= inv;
}

// row(r) for r in [0, rows), split across the model threads when rows x n is large enough
template <typename F>
void ForRows(int rows, int n, F&& row) {
  const int threads = static_cast<long>(rows) * n >= 65536 ? ModelThreads() : 1;
  if (threads <= 1) {
    for (int r = 0; r < rows; ++r) row(r);
    return;
  }
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int r = 0; r < rows; ++r) row(r);
}

}  // namespace

void AddLayerNorm(int rows, int n, float* x, int ldx, const float* add, int ldadd, const float* gamma,
                  const float* beta, float eps) {
  ForRows(rows, n, [&](int r) {
    AddLayerNormRow(n, x + static_cast<size_t>(r) * ldx,
                    add != nullptr ? add + static_cast<size_t>(r) * ldadd : nullptr, gamma, beta, eps);
  });
}

void GeluInPlace(int rows, int n, float* x, int ldx) {
  ForRows(rows, n, [&](int r) { GeluRow(x + static_cast<size_t>(r) * ldx, n); });
}

void ReluInPlace(int rows, int n, float* x, int ldx) {
  for (int r = 0; r < rows; ++r) {
    float* xr = x + static_cast<size_t>(r) * ldx;
    for (int i = 0; i < n; ++i) xr[i] = xr[i] > 0 ? xr[i] : 0.0f;
  }
}

void SoftmaxRows(int rows, int n, float* x, int ldx) {
  for (int r = 0; r < rows; ++r) SoftmaxRow(x + static_cast<size_t>(r) * ldx, n);
}

}  // namespace embert::model
