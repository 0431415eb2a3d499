#include "ops.h"

#include "gemm.h"

#include <cmath>
#include <cstddef>

namespace embert::model {

void AddLayerNorm(int rows, int n, float* x, int ldx, const float* add, int ldadd, const float* gamma,
                  const float* beta, float eps) {
  for (int r = 0; r < rows; ++r) {
    float* xr = x + static_cast<size_t>(r) * ldx;
    if (add != nullptr) {
      const float* ar = add + static_cast<size_t>(r) * ldadd;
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
}

namespace {

void GeluRow(float* x, int n) {
  for (int i = 0; i < n; ++i) {
    const float v = x[i];
    const float z = std::fabs(v) * 0.70710678118654752f;
    const float t = 1.0f / (1.0f + 0.3275911f * z);
    const float poly =
        t * (0.254829592f + t * (-0.284496736f + t * (1.421413741f + t * (-1.453152027f + t * 1.061405429f))));
    const float e = 1.0f - poly * FastExpNonPositive(-z * z);
    x[i] = 0.5f * v * (1.0f + (v < 0 ? -e : e));
  }
}

}  // namespace

void GeluInPlace(int rows, int n, float* x, int ldx) {
  const int threads = static_cast<long>(rows) * n >= 65536 ? ModelThreads() : 1;
  if (threads <= 1) {
    for (int r = 0; r < rows; ++r) GeluRow(x + static_cast<size_t>(r) * ldx, n);
    return;
  }
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int r = 0; r < rows; ++r) GeluRow(x + static_cast<size_t>(r) * ldx, n);
}

void ReluInPlace(int rows, int n, float* x, int ldx) {
  for (int r = 0; r < rows; ++r) {
    float* xr = x + static_cast<size_t>(r) * ldx;
    for (int i = 0; i < n; ++i) xr[i] = xr[i] > 0 ? xr[i] : 0.0f;
  }
}

void SoftmaxRows(int rows, int n, float* x, int ldx) {
  for (int r = 0; r < rows; ++r) {
    float* xr = x + static_cast<size_t>(r) * ldx;
    float mx = -INFINITY;
    for (int i = 0; i < n; ++i) mx = xr[i] > mx ? xr[i] : mx;
    float sum = 0;
    for (int i = 0; i < n; ++i) xr[i] = FastExpNonPositive(xr[i] - mx);
    for (int i = 0; i < n; ++i) sum += xr[i];
    const float inv = 1.0f / sum;
    for (int i = 0; i < n; ++i) xr[i] *= inv;
  }
}

}  // namespace embert::model
