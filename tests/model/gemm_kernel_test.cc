// The run-time GEMM kernel choice (embert/model/gemm_kernel.h): names, the
// EMBERT_GEMM_KERNEL override and its refusals, and every available kernel forced in turn
// against a double-precision reference and against each other on shapes that hit every
// remainder of the tiles (rows mod 6, outputs mod 16 and mod 64, one and two k-blocks).
#include "embert/model/gemm_kernel.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "sgemm.h"

namespace embert::model {
namespace {

using ::testing::HasSubstr;

constexpr GemmKernel kAll[] = {GemmKernel::kAvx512, GemmKernel::kAvx2, GemmKernel::kGeneric};

// restores the active kernel and EMBERT_GEMM_KERNEL after each test
class GemmKernelTest : public ::testing::Test {
 protected:
  void SetUp() override {
    saved_ = ActiveGemmKernel();
    const char* env = std::getenv("EMBERT_GEMM_KERNEL");
    had_env_ = env != nullptr;
    if (had_env_) env_ = env;
  }
  void TearDown() override {
    if (had_env_) {
      setenv("EMBERT_GEMM_KERNEL", env_.c_str(), 1);
    } else {
      unsetenv("EMBERT_GEMM_KERNEL");
    }
    EXPECT_TRUE(SetGemmKernel(saved_).ok());
  }
  GemmKernel saved_ = GemmKernel::kGeneric;
  bool had_env_ = false;
  std::string env_;
};

TEST_F(GemmKernelTest, NamesRoundTrip) {
  for (GemmKernel k : kAll) {
    const absl::StatusOr<GemmKernel> parsed = ParseGemmKernel(GemmKernelName(k));
    ASSERT_TRUE(parsed.ok()) << parsed.status();
    EXPECT_EQ(*parsed, k);
  }
  const absl::StatusOr<GemmKernel> bad = ParseGemmKernel("sse9");
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(bad.status().message()), HasSubstr("'sse9'"));
  EXPECT_FALSE(ParseGemmKernel("AVX2").ok());  // names are lower case
}

TEST_F(GemmKernelTest, GenericIsAlwaysAvailableAndTheDefaultIsTheFastest) {
  const std::vector<GemmKernel> avail = AvailableGemmKernels();
  ASSERT_FALSE(avail.empty());
  EXPECT_EQ(avail.back(), GemmKernel::kGeneric);
  EXPECT_TRUE(GemmKernelAvailable(GemmKernel::kGeneric));
  unsetenv("EMBERT_GEMM_KERNEL");
  const absl::StatusOr<GemmKernel> k = GemmKernelFromEnvironment();
  ASSERT_TRUE(k.ok()) << k.status();
  EXPECT_EQ(*k, avail.front());
#if defined(__x86_64__)
  EXPECT_EQ(GemmKernelAvailable(GemmKernel::kAvx512), static_cast<bool>(__builtin_cpu_supports("avx512f")));
  EXPECT_EQ(GemmKernelAvailable(GemmKernel::kAvx2),
            __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"));
#endif
}

TEST_F(GemmKernelTest, EnvironmentNamesAKernelOrIsRefused) {
  for (GemmKernel k : AvailableGemmKernels()) {
    setenv("EMBERT_GEMM_KERNEL", GemmKernelName(k), 1);
    const absl::StatusOr<GemmKernel> got = GemmKernelFromEnvironment();
    ASSERT_TRUE(got.ok()) << got.status();
    EXPECT_EQ(*got, k);
  }
  setenv("EMBERT_GEMM_KERNEL", "fastest", 1);
  const absl::StatusOr<GemmKernel> bad = GemmKernelFromEnvironment();
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(bad.status().message()), HasSubstr("EMBERT_GEMM_KERNEL"));
  EXPECT_THAT(std::string(bad.status().message()), HasSubstr("generic"));
  for (GemmKernel k : kAll) {
    if (GemmKernelAvailable(k)) continue;
    setenv("EMBERT_GEMM_KERNEL", GemmKernelName(k), 1);
    const absl::StatusOr<GemmKernel> lacking = GemmKernelFromEnvironment();
    EXPECT_EQ(lacking.status().code(), absl::StatusCode::kFailedPrecondition) << GemmKernelName(k);
    EXPECT_THAT(std::string(lacking.status().message()),
                HasSubstr(std::string("lacks the ") + GemmKernelName(k)));
  }
}

TEST_F(GemmKernelTest, SetForcesAnAvailableKernelAndRefusesOthers) {
  for (GemmKernel k : kAll) {
    const absl::Status s = SetGemmKernel(k);
    if (GemmKernelAvailable(k)) {
      ASSERT_TRUE(s.ok()) << s;
      EXPECT_EQ(ActiveGemmKernel(), k);
    } else {
      EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition);
      EXPECT_NE(ActiveGemmKernel(), k);
    }
  }
}

struct Problem {
  int rows, in, out;
  size_t ldx, ldy;
  std::vector<float> x, w, bias;
};

Problem Make(int rows, int in, int out, std::mt19937* rng) {
  Problem p{rows, in, out, static_cast<size_t>(in) + 1, static_cast<size_t>(out) + 3, {}, {}, {}};
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  p.x.resize(static_cast<size_t>(rows) * p.ldx);
  p.w.resize(static_cast<size_t>(out) * in);
  p.bias.resize(static_cast<size_t>(out));
  for (float& v : p.x) v = u(*rng);
  for (float& v : p.w) v = u(*rng);
  for (float& v : p.bias) v = u(*rng);
  return p;
}

// the kernel forced through SetGemmKernel, so that the default argument path is the one used
std::vector<float> ProductOn(GemmKernel k, const Problem& p, const SgemmWeight& w) {
  EXPECT_TRUE(SetGemmKernel(k).ok());
  std::vector<float> y(static_cast<size_t>(p.rows) * p.ldy, -7.0f);
  Sgemm(p.rows, p.x.data(), p.ldx, w, p.bias.data(), y.data(), p.ldy);
  return y;
}

void Skipped(GemmKernel k, std::vector<std::string>* skipped) {
  if (!GemmKernelAvailable(k)) skipped->push_back(GemmKernelName(k));
}

TEST_F(GemmKernelTest, EveryKernelMatchesTheReferenceAndTheOthers) {
  std::vector<std::string> skipped;
  for (GemmKernel k : kAll) Skipped(k, &skipped);
  const std::vector<GemmKernel> kernels = AvailableGemmKernels();
  std::mt19937 rng(26);
  // rows 1..13: every tile height, full tiles and a remainder; outputs 1..130: every
  // remainder of the 16-float group and of the 64-wide panel, up to three panels;
  // in 1..40 or 769..800 (two k-blocks, the second resumed from y)
  std::uniform_int_distribution<int> small_in(1, 40), deep_in(769, 800);
  for (int rows = 1; rows <= 13; ++rows) {
    for (int out = 1; out <= 130; ++out) {
      const int in = (rows + out) % 9 == 0 ? deep_in(rng) : small_in(rng);
      const Problem p = Make(rows, in, out, &rng);
      const SgemmWeight w = SgemmWeight::Pack(p.w.data(), out, in);
      std::map<GemmKernel, std::vector<float>> y;
      for (GemmKernel k : kernels) y[k] = ProductOn(k, p, w);
      int bad = 0;
      for (int r = 0; r < rows; ++r) {
        for (int c = 0; c < out; ++c) {
          double ref = p.bias[static_cast<size_t>(c)], mag = std::fabs(ref);
          for (int kk = 0; kk < in; ++kk) {
            const double t =
                static_cast<double>(p.x[static_cast<size_t>(r) * p.ldx + static_cast<size_t>(kk)]) *
                p.w[static_cast<size_t>(c) * in + static_cast<size_t>(kk)];
            ref += t;
            mag += std::fabs(t);
          }
          // the float summation bound gamma_(in+1) * sum |terms| for each kernel, so
          // two kernels differ by at most twice it
          const double tol = (in + 1) * (FLT_EPSILON / 2) * mag + 1e-30;
          const size_t at = static_cast<size_t>(r) * p.ldy + static_cast<size_t>(c);
          for (GemmKernel k : kernels) {
            const float got = y[k][at];
            if (!(std::fabs(got - ref) <= tol) && ++bad <= 3) {
              ADD_FAILURE() << GemmKernelName(k) << " rows " << rows << " in " << in << " out " << out
                            << ": y[" << r << "][" << c << "] = " << got << ", reference " << ref << ", tol "
                            << tol;
            }
            const float other = y[kernels.front()][at];
            if (!(std::fabs(got - other) <= 2 * tol) && ++bad <= 3) {
              ADD_FAILURE() << GemmKernelName(k) << " and " << GemmKernelName(kernels.front())
                            << " differ at [" << r << "][" << c << "]: " << got << " vs " << other;
            }
          }
        }
        for (GemmKernel k : kernels) {
          for (size_t c = static_cast<size_t>(out); c < p.ldy; ++c) {
            ASSERT_EQ(y[k][static_cast<size_t>(r) * p.ldy + c], -7.0f)
                << GemmKernelName(k) << " wrote column " << c << " past out " << out;
          }
        }
      }
      ASSERT_EQ(bad, 0) << "rows " << rows << " in " << in << " out " << out;
      // the two vector kernels run the same fused chain per output: the same bits
      if (y.count(GemmKernel::kAvx512) != 0 && y.count(GemmKernel::kAvx2) != 0) {
        ASSERT_EQ(std::memcmp(y[GemmKernel::kAvx512].data(), y[GemmKernel::kAvx2].data(),
                              sizeof(float) * y[GemmKernel::kAvx2].size()),
                  0)
            << "avx512 and avx2 differ: rows " << rows << " in " << in << " out " << out;
      }
    }
  }
  if (!skipped.empty()) {
    GTEST_SKIP() << "this CPU lacks the " << ::testing::PrintToString(skipped)
                 << " kernel(s): compiled in, not run; the others agreed";
  }
}

}  // namespace
}  // namespace embert::model
