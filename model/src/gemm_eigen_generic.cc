// Eigen's products at the build's base instruction set (gemm_eigen.h).
#define EMBERT_EIGEN_PRODUCTS GenericProducts
#include "gemm_eigen.h"

#include <algorithm>
#include <cstddef>

#include "gemm_eigen.inc"
