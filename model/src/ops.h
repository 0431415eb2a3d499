// Row-wise kernels: layer norm, activations, softmax. Row-major [rows, n].
#ifndef EMBERT_MODEL_SRC_OPS_H_
#define EMBERT_MODEL_SRC_OPS_H_

namespace embert::model {

// x[r] = LN(x[r] + add[r]) * gamma + beta; add may be null.
void AddLayerNorm(int rows, int n, float* x, int ldx, const float* add, int ldadd, const float* gamma,
                  const float* beta, float eps);
// exact (erf) GELU in place
void GeluInPlace(int rows, int n, float* x, int ldx);
void ReluInPlace(int rows, int n, float* x, int ldx);
// softmax of each row in place; -inf entries get probability 0
void SoftmaxRows(int rows, int n, float* x, int ldx);

}  // namespace embert::model

#endif  // EMBERT_MODEL_SRC_OPS_H_
