// The body of gemm_eigen_{generic,avx2,avx512}.cc (gemm_eigen.h): Eigen's GEBP product on
// caller-owned packing buffers. The including file defines EMBERT_EIGEN_PRODUCTS, the
// name of the Products it exports.
#include "Eigen/Core"

namespace embert::model::eigen_gemm {
namespace {

using Eigen::Index;
namespace ei = Eigen::internal;

// level3_blocking whose panels are the caller's buffers
class ScratchBlocking : public ei::level3_blocking<float, float> {
 public:
  ScratchBlocking(Index m, Index n, Index k, float* block_a, float* block_b) {
    m_mc = m;
    m_nc = n;
    m_kc = k;
    ei::computeProductBlockingSizes<float, float, 1, Index>(m_kc, m_mc, m_nc, 1);
    m_blockA = block_a;
    m_blockB = block_b;
  }
  Index kc() const { return m_kc; }
  Index mc() const { return m_mc; }
  Index nc() const { return m_nc; }
};

// col-major view: C^T[n, m] += op(B)[n, k] * A^T[k, m]
template <int LhsOrder>
void Run(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc, float alpha,
         float* block_a, float* block_b) {
  if (m <= 0 || n <= 0 || k <= 0) return;
  ScratchBlocking blocking(n, m, k, block_a, block_b);
  ei::general_matrix_matrix_product<Index, float, LhsOrder, false, float, Eigen::ColMajor, false, Eigen::ColMajor,
                                    1>::run(n, m, k, b, ldb, a, lda, c, 1, ldc, alpha, blocking, nullptr);
}

void Nt(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc, float alpha,
        float* block_a, float* block_b) {
  Run<Eigen::RowMajor>(m, n, k, a, lda, b, ldb, c, ldc, alpha, block_a, block_b);
}

void Nn(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc, float alpha,
        float* block_a, float* block_b) {
  Run<Eigen::ColMajor>(m, n, k, a, lda, b, ldb, c, ldc, alpha, block_a, block_b);
}

// the col-major product of Run has n rows and m columns
void Blocking(int m, int n, int k, size_t* block_a, size_t* block_b) {
  const ScratchBlocking blocking(n, m, k, nullptr, nullptr);
  *block_a = static_cast<size_t>(blocking.kc() * std::min<Index>(n, blocking.mc()));
  *block_b = static_cast<size_t>(blocking.kc() * std::min<Index>(m, blocking.nc()));
}

constexpr Products kProducts = {Nt, Nn, Blocking};

}  // namespace

const Products& EMBERT_EIGEN_PRODUCTS() { return kProducts; }

}  // namespace embert::model::eigen_gemm
