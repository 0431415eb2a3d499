// Eigen's GEBP products (gemm.h's GemmNT / GemmNN) compiled three times, once per
// instruction set, by gemm_eigen_{generic,avx2,avx512}.cc. Eigen picks its packets and
// micro-kernels at compile time, so the vector TUs are compiled with -mavx2 -mfma or
// -mavx512f and rename Eigen's namespace (#define Eigen ...) so that none of their
// instantiations can stand in for another TU's; gemm.cc calls the one of the active
// GEMM kernel (gemm_kernel.h).
#ifndef EMBERT_MODEL_SRC_GEMM_EIGEN_H_
#define EMBERT_MODEL_SRC_GEMM_EIGEN_H_

#include <cstddef>

namespace embert::model {

struct GemmScratch;

namespace eigen_gemm {

// C += alpha * A * op(B), row-major; op(B) = B^T (nt) or B (nn)
using ProductFn = void (*)(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c,
                           int ldc, float alpha, float* block_a, float* block_b);

struct Products {
  ProductFn nt;
  ProductFn nn;
  // floats of the packing buffers A and B that a [m, n] x k product needs
  void (*blocking)(int m, int n, int k, size_t* block_a, size_t* block_b);
};

// null where the build has no such variant (not x86-64)
const Products& GenericProducts();
const Products* Avx2Products();
const Products* Avx512Products();

}  // namespace eigen_gemm
}  // namespace embert::model

#endif  // EMBERT_MODEL_SRC_GEMM_EIGEN_H_
