// Eigen's products compiled with -mavx2 -mfma (model/CMakeLists.txt) and Eigen's namespace renamed
// (gemm_eigen.h); gemm.cc calls them only where cpuid reports the instructions.
#include "gemm_eigen.h"

#include <algorithm>
#include <cstddef>

#if defined(__AVX2__) && defined(__FMA__)
#define Eigen EmbertEigen_avx2
namespace embert::model::eigen_gemm {
const Products& Avx2ProductsImpl();
const Products* Avx2Products() { return &Avx2ProductsImpl(); }
}  // namespace embert::model::eigen_gemm
#define EMBERT_EIGEN_PRODUCTS Avx2ProductsImpl
#include "gemm_eigen.inc"
#else
namespace embert::model::eigen_gemm {
const Products* Avx2Products() { return nullptr; }
}  // namespace embert::model::eigen_gemm
#endif
