// The packed-weight product (model/src/sgemm.h): against a double-precision reference on
// odd shapes, and bit-exact row independence (a row's value does not depend on the rows
// beside it in the call, on its place, or on how the columns are split).
#include "sgemm.h"

#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <cstring>
#include <ostream>
#include <random>
#include <string>
#include <utility>
#include <vector>

namespace embert::model {

// names the kernel in test output
void PrintTo(GemmKernel k, std::ostream* os) { *os << GemmKernelName(k); }

namespace {

struct Problem {
  int rows, in, out;
  size_t ldx, ldy;
  std::vector<float> x, w, bias;
};

Problem Make(int rows, int in, int out, unsigned seed) {
  Problem p{rows, in, out, static_cast<size_t>(in) + 3, static_cast<size_t>(out) + 5, {}, {}, {}};
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  p.x.resize(static_cast<size_t>(rows) * p.ldx);
  p.w.resize(static_cast<size_t>(out) * in);
  p.bias.resize(static_cast<size_t>(out));
  for (float& v : p.x) v = u(rng);
  for (float& v : p.w) v = u(rng);
  for (float& v : p.bias) v = u(rng);
  return p;
}

constexpr float kSentinel = 12345.0f;

// y [rows, ldy] filled with the sentinel, then the product into it
std::vector<float> Product(const Problem& p, const SgemmWeight& w, bool bias, GemmKernel kernel) {
  std::vector<float> y(static_cast<size_t>(p.rows) * p.ldy, kSentinel);
  Sgemm(p.rows, p.x.data(), p.ldx, w, bias ? p.bias.data() : nullptr, y.data(), p.ldy, kernel);
  return y;
}

// each kernel passed explicitly; one the CPU lacks is skipped
class SgemmTest : public ::testing::TestWithParam<GemmKernel> {
 protected:
  void SetUp() override {
    if (!GemmKernelAvailable(GetParam())) {
      GTEST_SKIP() << "this CPU lacks the " << GemmKernelName(GetParam()) << " kernel (compiled in, not run)";
    }
  }
};

TEST_P(SgemmTest, MatchesDoubleReferenceOnOddShapes) {
  // in 1000: two k-blocks, the second resumed from y
  const int shapes[][2] = {{37, 45}, {300, 200}, {768, 70}, {1000, 33}, {1, 1}, {129, 17}};
  for (int rows : {1, 7, 91, 93, 733}) {
    for (const auto& s : shapes) {
      const int in = s[0], out = s[1];
      const Problem p = Make(rows, in, out, static_cast<unsigned>(rows * 131 + in * 7 + out));
      const SgemmWeight w = SgemmWeight::Pack(p.w.data(), out, in);
      for (bool bias : {false, true}) {
        SCOPED_TRACE("rows " + std::to_string(rows) + " in " + std::to_string(in) + " out " +
                     std::to_string(out) + (bias ? " bias" : " no bias"));
        const std::vector<float> y = Product(p, w, bias, GetParam());
        int bad = 0;
        for (int r = 0; r < rows; ++r) {
          for (int c = 0; c < out; ++c) {
            double ref = bias ? p.bias[static_cast<size_t>(c)] : 0.0, mag = std::fabs(ref);
            for (int k = 0; k < in; ++k) {
              const double t =
                  static_cast<double>(p.x[static_cast<size_t>(r) * p.ldx + static_cast<size_t>(k)]) *
                  p.w[static_cast<size_t>(c) * in + static_cast<size_t>(k)];
              ref += t;
              mag += std::fabs(t);
            }
            // the float summation bound gamma_(in+1) * sum |terms|
            const double tol = (in + 1) * (FLT_EPSILON / 2) * mag + 1e-30;
            const float got = y[static_cast<size_t>(r) * p.ldy + static_cast<size_t>(c)];
            if (!(std::fabs(got - ref) <= tol) && ++bad <= 3) {
              ADD_FAILURE() << "y[" << r << "][" << c << "] = " << got << ", reference " << ref << ", tol "
                            << tol;
            }
          }
          for (size_t c = static_cast<size_t>(out); c < p.ldy; ++c) {
            ASSERT_EQ(y[static_cast<size_t>(r) * p.ldy + c], kSentinel)
                << "column " << c << " past out written";
          }
        }
        EXPECT_EQ(bad, 0);
      }
    }
  }
}

TEST_P(SgemmTest, RowValueIndependentOfTheCall) {
  const int rows = 733, in = 900, out = 200;  // two k-blocks
  const Problem p = Make(rows, in, out, 7);
  const SgemmWeight w = SgemmWeight::Pack(p.w.data(), out, in);
  const std::vector<float> all = Product(p, w, true, GetParam());
  auto same_rows = [&](int r0, int n, const std::vector<float>& y, const std::string& what) {
    for (int r = 0; r < n; ++r) {
      const float* a = all.data() + static_cast<size_t>(r0 + r) * p.ldy;
      const float* b = y.data() + static_cast<size_t>(r) * p.ldy;
      ASSERT_EQ(std::memcmp(a, b, sizeof(float) * out), 0) << what << ": row " << r0 + r << " differs";
    }
  };
  // each row alone, and blocks of other sizes at other offsets
  const int blocks[][2] = {{0, 1}, {5, 1}, {732, 1}, {1, 7}, {3, 91}, {100, 93}, {640, 93}, {11, 500}};
  for (const auto& b : blocks) {
    std::vector<float> y(static_cast<size_t>(b[1]) * p.ldy, kSentinel);
    Sgemm(b[1], p.x.data() + static_cast<size_t>(b[0]) * p.ldx, p.ldx, w, p.bias.data(), y.data(), p.ldy,
          GetParam());
    same_rows(b[0], b[1], y, "rows [" + std::to_string(b[0]) + ", +" + std::to_string(b[1]) + ")");
  }
  for (int r = 0; r < rows; r += 37) {
    std::vector<float> y(p.ldy, kSentinel);
    Sgemm(1, p.x.data() + static_cast<size_t>(r) * p.ldx, p.ldx, w, p.bias.data(), y.data(), p.ldy,
          GetParam());
    same_rows(r, 1, y, "single row");
  }
  // the columns split into panel ranges, as the threads split them
  std::vector<float> split(static_cast<size_t>(rows) * p.ldy, kSentinel);
  for (int q = 0; q < w.panels(); ++q) {
    SgemmPanels(rows, p.x.data(), p.ldx, w, p.bias.data(), split.data(), p.ldy, q, q + 1, GetParam());
  }
  same_rows(0, rows, split, "panel by panel");
}

TEST_P(SgemmTest, StackedWeightsEqualTheirConcatenation) {
  const Problem a = Make(1, 40, 70, 1), b = Make(1, 40, 30, 2), x = Make(19, 40, 100, 3);
  std::vector<float> cat(a.w);
  cat.insert(cat.end(), b.w.begin(), b.w.end());
  const SgemmWeight one = SgemmWeight::Pack(cat.data(), 100, 40);
  const SgemmWeight stacked = SgemmWeight::PackStacked({a.w.data(), b.w.data()}, {70, 30}, 40);
  ASSERT_EQ(stacked.out(), 100);
  EXPECT_EQ(Product(x, one, true, GetParam()), Product(x, stacked, true, GetParam()));
}

TEST_P(SgemmTest, EmptyInnerDimensionGivesTheBias) {
  const Problem p = Make(3, 0, 20, 4);
  const SgemmWeight w = SgemmWeight::Pack(p.w.data(), 20, 0);
  const std::vector<float> y = Product(p, w, true, GetParam());
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 20; ++c)
      EXPECT_EQ(y[static_cast<size_t>(r) * p.ldy + static_cast<size_t>(c)], p.bias[static_cast<size_t>(c)]);
  }
  const std::vector<float> z = Product(p, w, false, GetParam());
  EXPECT_EQ(z[0], 0.0f);
}

// The vector kernels (avx512, avx2) compute each output as std::fma(x[k], w[k], acc) for
// k = 0 .. in-1 from the bias: bit for bit, so a model gives the same outputs on either.
class SgemmVectorTest : public SgemmTest {};

TEST_P(SgemmVectorTest, EqualsTheFusedChainBitForBit) {
  // rows 1..6 and 13 (every tile height), outputs across partial panels, two k-blocks
  for (int rows : {1, 2, 3, 4, 5, 6, 13}) {
    for (const auto& s : {std::pair{45, 37}, std::pair{1000, 200}, std::pair{96, 17}}) {
      const int in = s.first, out = s.second;
      const Problem p = Make(rows, in, out, static_cast<unsigned>(rows * 17 + out));
      const SgemmWeight w = SgemmWeight::Pack(p.w.data(), out, in);
      const std::vector<float> y = Product(p, w, true, GetParam());
      int bad = 0;
      for (int r = 0; r < rows; ++r) {
        for (int c = 0; c < out; ++c) {
          float acc = p.bias[static_cast<size_t>(c)];
          for (int k = 0; k < in; ++k) {
            acc = std::fma(p.x[static_cast<size_t>(r) * p.ldx + static_cast<size_t>(k)],
                           p.w[static_cast<size_t>(c) * in + static_cast<size_t>(k)], acc);
          }
          const float got = y[static_cast<size_t>(r) * p.ldy + static_cast<size_t>(c)];
          if (std::memcmp(&got, &acc, sizeof(float)) != 0 && ++bad <= 3) {
            ADD_FAILURE() << GemmKernelName(GetParam()) << " rows " << rows << " in " << in << " out " << out
                          << ": y[" << r << "][" << c << "] = " << got << ", fused chain " << acc;
          }
        }
      }
      EXPECT_EQ(bad, 0);
    }
  }
}

TEST(SgemmWeightTest, PanelsAndWidths) {
  const std::vector<float> w(static_cast<size_t>(200) * 3, 1.0f);
  const SgemmWeight p = SgemmWeight::Pack(w.data(), 200, 3);
  EXPECT_EQ(p.panels(), 4);
  EXPECT_EQ(p.PanelWidth(0), kSgemmPanel);
  EXPECT_EQ(p.PanelWidth(3), 16);  // 200 = 3 * 64 + 8, padded to one vector
  EXPECT_EQ(p.bytes(), (3 * 64 + 16) * 3 * sizeof(float));
  EXPECT_EQ(reinterpret_cast<uintptr_t>(p.panel(0)) % 64, 0u);
}

INSTANTIATE_TEST_SUITE_P(Kernels, SgemmTest,
                         ::testing::Values(GemmKernel::kAvx512, GemmKernel::kAvx2, GemmKernel::kGeneric),
                         [](const ::testing::TestParamInfo<GemmKernel>& i) {
                           return std::string(GemmKernelName(i.param));
                         });
INSTANTIATE_TEST_SUITE_P(VectorKernels, SgemmVectorTest,
                         ::testing::Values(GemmKernel::kAvx512, GemmKernel::kAvx2),
                         [](const ::testing::TestParamInfo<GemmKernel>& i) {
                           return std::string(GemmKernelName(i.param));
                         });

}  // namespace
}  // namespace embert::model
