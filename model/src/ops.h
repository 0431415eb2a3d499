// Row-wise kernels: layer norm, activations, softmax. Row-major [rows, n].
#ifndef EMBERT_MODEL_SRC_OPS_H_
#define EMBERT_MODEL_SRC_OPS_H_

#include <cmath>
#include <cstdint>
#include <cstring>

namespace embert::model {

// exp(x) for x <= 0 (0 below -87), a few ulp; plain float arithmetic so loops vectorise.
// NaN gives NaN (and no undefined float-to-int conversion on the way).
inline float FastExpNonPositive(float x) {
  const float xc = x >= -87.0f ? x : -87.0f;  // NaN: -87
  // round to nearest (even) by adding and taking away 1.5 * 2^23, not std::nearbyint,
  // which the base x86-64 ISA has no vector instruction for (|xc| * log2(e) < 2^22)
  const float n = (xc * 1.44269504088896341f + 12582912.0f) - 12582912.0f;
  const float r = xc - n * 0.693359375f - n * -2.12194440e-4f;
  float p = 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  p = p * r * r + r + 1.0f;
  const int32_t bits = (static_cast<int32_t>(n) + 127) << 23;
  float scale;
  std::memcpy(&scale, &bits, sizeof(scale));
  return x >= -87.0f ? p * scale : (x < -87.0f ? 0.0f : x);
}

// x[r] = LN(x[r] + add[r]) * gamma + beta; add may be null.
void AddLayerNorm(int rows, int n, float* x, int ldx, const float* add, int ldadd, const float* gamma,
                  const float* beta, float eps);
// erf GELU in place (erf to ~5e-7 absolute, Abramowitz-Stegun 7.1.26, as
// PyTorch's vectorised erf); rows split across the model threads
void GeluInPlace(int rows, int n, float* x, int ldx);
void ReluInPlace(int rows, int n, float* x, int ldx);
// softmax of each row in place; -inf entries get probability 0
void SoftmaxRows(int rows, int n, float* x, int ldx);

}  // namespace embert::model

#endif  // EMBERT_MODEL_SRC_OPS_H_
