#include "ops.h"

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

void GeluInPlace(int rows, int n, float* x, int ldx) {
  for (int r = 0; r < rows; ++r) {
    float* xr = x + static_cast<size_t>(r) * ldx;
    for (int i = 0; i < n; ++i) xr[i] = 0.5f * xr[i] * (1.0f + std::erf(xr[i] * 0.70710678118654752f));
  }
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
    for (int i = 0; i < n; ++i) {
      xr[i] = std::exp(xr[i] - mx);
      sum += xr[i];
    }
    const float inv = 1.0f / sum;
    for (int i = 0; i < n; ++i) xr[i] *= inv;
  }
}

}  // namespace embert::model
