// Eigen's products compiled with -mavx512f -mfma (model/CMakeLists.txt) and Eigen's namespace renamed
// (gemm_eigen.h); gemm.cc calls them only where cpuid reports the instructions.
#include "gemm_eigen.h"

#include <algorithm>
#include <cstddef>

#if defined(__AVX512F__)
#define Eigen EmbertEigen_avx512
namespace embert::model::eigen_gemm {
const Products& Avx512ProductsImpl();
const Products* Avx512Products() { return &Avx512ProductsImpl(); }
}  // namespace embert::model::eigen_gemm
#define EMBERT_EIGEN_PRODUCTS Avx512ProductsImpl
#include "gemm_eigen.inc"
#else
namespace embert::model::eigen_gemm {
const Products* Avx512Products() { return nullptr; }
}  // namespace embert::model::eigen_gemm
#endif
