// The int8 product (model/src/qgemm.h) on each int8 kernel this CPU runs: the quantiser and the
// product against a scalar reference written here, to the bit, on shapes that hit every
// remainder (rows mod 6, outputs mod 16 and mod 64, in mod 4 with odd in); the error against
// the fp32 product within the bound the quantisation implies; the threaded Linear and stacked
// packing giving the same bits; and the int8 kernel chosen beside each fp32 kernel.
#include "qgemm.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "embert/model/model.h"
#include "gemm.h"

namespace embert::model {
namespace {

constexpr Int8Kernel kAllInt8[] = {Int8Kernel::kAvx512Vnni, Int8Kernel::kAvx2, Int8Kernel::kGeneric};

// the reference quantiser: scale = max|x| / 127, code = round half to even of x / scale
void ReferenceQuantize(const float* x, int in, std::vector<int>* codes, float* scale) {
  float amax = 0;
  bool finite = true;
  for (int k = 0; k < in; ++k) {
    amax = std::max(amax, std::fabs(x[k]));
    finite = finite && std::isfinite(x[k]);
  }
  *scale = finite ? amax / 127.0f : std::numeric_limits<float>::quiet_NaN();
  codes->assign(static_cast<size_t>(in), 0);
  if (!(*scale > 0)) return;
  for (int k = 0; k < in; ++k) {
    const float r = std::nearbyint(x[k] / *scale);
    (*codes)[static_cast<size_t>(k)] = static_cast<int>(std::max(-127.0f, std::min(127.0f, r)));
  }
}

// the code a kernel's layout stores for `code`
int Stored(Int8Kernel k, int code) { return k == Int8Kernel::kAvx512Vnni ? code + 128 : code & 0xff; }

std::vector<Int8Kernel> Available(std::vector<std::string>* skipped) {
  std::vector<Int8Kernel> out;
  for (Int8Kernel k : kAllInt8) {
    if (Int8KernelAvailable(k)) {
      out.push_back(k);
    } else {
      skipped->push_back(Int8KernelName(k));
    }
  }
  return out;
}

#define SKIP_LACKING(skipped)                                                \
  if (!(skipped).empty())                                                    \
  GTEST_SKIP() << "this CPU lacks the " << ::testing::PrintToString(skipped) \
               << " int8 kernel(s): compiled in, not run; the others passed"

TEST(QgemmTest, KernelChoiceFollowsTheFp32KernelAndTheCpu) {
  EXPECT_TRUE(Int8KernelAvailable(Int8Kernel::kGeneric));
  EXPECT_EQ(Int8KernelFor(GemmKernel::kGeneric), Int8Kernel::kGeneric);
#if defined(__x86_64__)
  const bool vnni = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
                    __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512vnni");
  EXPECT_EQ(Int8KernelAvailable(Int8Kernel::kAvx512Vnni), vnni);
  EXPECT_EQ(Int8KernelAvailable(Int8Kernel::kAvx2), static_cast<bool>(__builtin_cpu_supports("avx2")));
  if (GemmKernelAvailable(GemmKernel::kAvx2)) {
    EXPECT_EQ(Int8KernelFor(GemmKernel::kAvx2), Int8Kernel::kAvx2);
  }
  if (GemmKernelAvailable(GemmKernel::kAvx512)) {
    EXPECT_EQ(Int8KernelFor(GemmKernel::kAvx512), vnni ? Int8Kernel::kAvx512Vnni : Int8Kernel::kAvx2);
  }
#endif
  for (GemmKernel k : {GemmKernel::kAvx512, GemmKernel::kAvx2}) {
    if (!GemmKernelAvailable(k)) {
      EXPECT_EQ(Int8KernelFor(k), Int8Kernel::kGeneric) << GemmKernelName(k);
    }
  }
  EXPECT_STREQ(Int8KernelName(Int8Kernel::kAvx512Vnni), "avx512-vnni");
}

// rows with ties (x / scale exactly k + 0.5), a zero row, a non-finite one and random ones
std::vector<std::vector<float>> QuantizerRows(std::mt19937* rng) {
  std::vector<std::vector<float>> rows;
  std::uniform_real_distribution<float> u(-3.0f, 3.0f);
  for (int in : {1, 2, 3, 4, 5, 15, 16, 17, 31, 33, 64, 100, 257}) {
    std::vector<float> r(static_cast<size_t>(in));
    for (float& v : r) v = u(*rng);
    rows.push_back(r);
  }
  // amax 127: scale 1, so x = k + 0.5 is a tie (round to even: 0.5 -> 0, 1.5 -> 2, -2.5 -> -2)
  rows.push_back({127.0f, 0.5f, 1.5f, 2.5f, -0.5f, -1.5f, -2.5f, 126.5f, -126.5f});
  rows.push_back(std::vector<float>(19, 0.0f));
  rows.push_back({1.0f, std::numeric_limits<float>::infinity(), 2.0f});
  rows.push_back({1.0f, 2.0f, std::numeric_limits<float>::quiet_NaN(), 3.0f, 4.0f});
  return rows;
}

TEST(QgemmTest, QuantizerMatchesTheReferenceOnEveryKernel) {
  std::vector<std::string> skipped;
  const std::vector<Int8Kernel> kernels = Available(&skipped);
  std::mt19937 rng(8);
  for (const std::vector<float>& row : QuantizerRows(&rng)) {
    const int in = static_cast<int>(row.size());
    std::vector<int> codes;
    float ref_scale;
    ReferenceQuantize(row.data(), in, &codes, &ref_scale);
    const size_t bytes = QuantizedRowBytes(in);
    ASSERT_EQ(bytes % 4, 0u);
    for (Int8Kernel k : kernels) {
      std::vector<uint8_t> q(bytes + 8, 0xee);
      float scale = -1;
      QuantizeRows(1, row.data(), row.size(), in, q.data(), bytes, &scale, k);
      if (std::isnan(ref_scale)) {
        EXPECT_TRUE(std::isnan(scale)) << Int8KernelName(k) << " in " << in;
      } else {
        EXPECT_EQ(scale, ref_scale) << Int8KernelName(k) << " in " << in;
      }
      for (size_t i = 0; i < bytes; ++i) {
        const int code = i < codes.size() && !std::isnan(ref_scale) ? codes[i] : 0;
        ASSERT_EQ(q[i], Stored(k, code)) << Int8KernelName(k) << " in " << in << " at " << i;
      }
      EXPECT_EQ(q[bytes], 0xee) << Int8KernelName(k) << " wrote past the row";
    }
  }
  // the ties, spelled out
  std::vector<int> codes;
  float scale;
  const std::vector<float> ties = {127.0f, 0.5f, 1.5f, 2.5f, -0.5f, -1.5f, -2.5f, 126.5f, -126.5f};
  ReferenceQuantize(ties.data(), 9, &codes, &scale);
  EXPECT_EQ(codes, (std::vector<int>{127, 0, 2, 2, 0, -2, -2, 126, -126}));
  SKIP_LACKING(skipped);
}

struct Problem {
  int rows, in, out;
  size_t ldx, ldy;
  std::vector<float> x, w, bias;
  std::vector<int8_t> q;
  std::vector<float> scale;
};

Problem Make(int rows, int in, int out, std::mt19937* rng) {
  Problem p{rows, in, out, static_cast<size_t>(in) + 3, static_cast<size_t>(out) + 5, {}, {}, {}, {}, {}};
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  p.x.resize(static_cast<size_t>(rows) * p.ldx);
  p.w.resize(static_cast<size_t>(out) * in);
  p.bias.resize(static_cast<size_t>(out));
  for (float& v : p.x) v = u(*rng);
  for (float& v : p.w) v = u(*rng);
  for (float& v : p.bias) v = u(*rng);
  // one all-zero weight row and one all-zero input row: scale 0
  if (out > 2) std::fill(p.w.begin() + in, p.w.begin() + 2 * in, 0.0f);
  if (rows > 3)
    std::fill(p.x.begin() + 3 * static_cast<long>(p.ldx), p.x.begin() + 4 * static_cast<long>(p.ldx), 0.0f);
  p.q.resize(p.w.size());
  p.scale.resize(static_cast<size_t>(out));
  QuantizeWeightRows(p.w.data(), out, in, p.q.data(), p.scale.data());
  return p;
}

// y of the reference: exact integer sums, then the dequantisation rounded step by step
// (volatile: no fused multiply-add whatever the flags)
std::vector<float> Reference(const Problem& p, std::vector<double>* bound) {
  std::vector<float> y(static_cast<size_t>(p.rows) * p.ldy, -7.0f);
  bound->assign(y.size(), 0.0);
  for (int r = 0; r < p.rows; ++r) {
    std::vector<int> xq;
    float xs;
    ReferenceQuantize(p.x.data() + static_cast<size_t>(r) * p.ldx, p.in, &xq, &xs);
    for (int c = 0; c < p.out; ++c) {
      int64_t acc = 0;
      double err = 0;
      for (int k = 0; k < p.in; ++k) {
        const int wq = p.q[static_cast<size_t>(c) * p.in + k];
        acc += static_cast<int64_t>(xq[static_cast<size_t>(k)]) * wq;
        err += 0.5 * std::abs(xq[static_cast<size_t>(k)]) + 0.5 * std::abs(wq) + 0.25;
      }
      volatile float s = xs * p.scale[static_cast<size_t>(c)];
      volatile float v = static_cast<float>(acc) * s;
      const size_t at = static_cast<size_t>(r) * p.ldy + static_cast<size_t>(c);
      y[at] = v + p.bias[static_cast<size_t>(c)];
      // |x w - sx sw xq wq| <= sx sw (|xq| / 2 + |wq| / 2 + 1 / 4) per term, plus float slack
      (*bound)[at] = static_cast<double>(s) * err * (1 + 1e-5) + 1e-5 * std::fabs(y[at]) + 1e-30;
    }
  }
  return y;
}

std::vector<float> Int8Product(const Problem& p, const QWeight& w, Int8Kernel k) {
  const size_t ldq = QuantizedRowBytes(p.in) + 4;  // a stride past the row, too
  std::vector<uint8_t> q(static_cast<size_t>(p.rows) * ldq);
  std::vector<float> xs(static_cast<size_t>(p.rows));
  QuantizeRows(p.rows, p.x.data(), p.ldx, p.in, q.data(), ldq, xs.data(), k);
  std::vector<float> y(static_cast<size_t>(p.rows) * p.ldy, -7.0f);
  QgemmPanels(p.rows, q.data(), ldq, xs.data(), w, p.bias.data(), y.data(), p.ldy, 0, w.panels(), k);
  return y;
}

// the fp32 product in double
double Fp32(const Problem& p, int r, int c) {
  double ref = p.bias[static_cast<size_t>(c)];
  for (int k = 0; k < p.in; ++k) {
    ref +=
        static_cast<double>(p.x[static_cast<size_t>(r) * p.ldx + k]) * p.w[static_cast<size_t>(c) * p.in + k];
  }
  return ref;
}

void Check(const Problem& p, Int8Kernel k, const std::vector<float>& y, const std::vector<float>& ref,
           const std::vector<double>& bound) {
  for (int r = 0; r < p.rows; ++r) {
    for (size_t c = 0; c < p.ldy; ++c) {
      const size_t at = static_cast<size_t>(r) * p.ldy + c;
      if (c >= static_cast<size_t>(p.out)) {
        ASSERT_EQ(y[at], -7.0f) << Int8KernelName(k) << " wrote column " << c << " past out " << p.out;
        continue;
      }
      ASSERT_EQ(std::memcmp(&y[at], &ref[at], sizeof(float)), 0)
          << Int8KernelName(k) << " rows " << p.rows << " in " << p.in << " out " << p.out << ": y[" << r
          << "][" << c << "] = " << y[at] << ", reference " << ref[at];
      const double fp32 = Fp32(p, r, static_cast<int>(c));
      ASSERT_LE(std::fabs(y[at] - fp32), bound[at])
          << Int8KernelName(k) << " rows " << p.rows << " in " << p.in << " out " << p.out << " [" << r
          << "][" << c << "]: int8 " << y[at] << " fp32 " << fp32;
    }
  }
}

TEST(QgemmTest, EveryKernelMatchesTheScalarReferenceToTheBit) {
  std::vector<std::string> skipped;
  const std::vector<Int8Kernel> kernels = Available(&skipped);
  std::mt19937 rng(27);
  // rows 1..13: every tile height; outputs 1..130: every remainder of the 16-lane group and the
  // 64-wide panel; in: odd, even, every remainder of 4, and a deep one
  const int ins[] = {1, 2, 3, 4, 5, 7, 9, 31, 33, 66, 127, 259};
  int n = 0;
  for (int rows = 1; rows <= 13; ++rows) {
    for (int out = 1; out <= 130; ++out, ++n) {
      const int in = ins[n % 12];
      const Problem p = Make(rows, in, out, &rng);
      const QWeight w = QWeight::PackStacked({p.q.data()}, {p.scale.data()}, {out}, in);
      std::vector<double> bound;
      const std::vector<float> ref = Reference(p, &bound);
      for (Int8Kernel k : kernels) Check(p, k, Int8Product(p, w, k), ref, bound);
      if (::testing::Test::HasFatalFailure()) return;
    }
  }
  SKIP_LACKING(skipped);
}

TEST(QgemmTest, NonFiniteInputRowGivesNanOutputsOnlyInThatRow) {
  std::mt19937 rng(3);
  Problem p = Make(4, 37, 70, &rng);
  p.x[static_cast<size_t>(2) * p.ldx + 5] = std::numeric_limits<float>::infinity();
  const QWeight w = QWeight::PackStacked({p.q.data()}, {p.scale.data()}, {p.out}, p.in);
  std::vector<std::string> skipped;
  for (Int8Kernel k : Available(&skipped)) {
    const std::vector<float> y = Int8Product(p, w, k);
    for (int r = 0; r < p.rows; ++r) {
      for (int c = 0; c < p.out; ++c) {
        EXPECT_EQ(std::isnan(y[static_cast<size_t>(r) * p.ldy + c]), r == 2) << Int8KernelName(k) << " " << r;
      }
    }
  }
  SKIP_LACKING(skipped);
}

TEST(QgemmTest, StackedPackingEqualsTheConcatenation) {
  std::mt19937 rng(5);
  const Problem a = Make(7, 45, 70, &rng), b = Make(7, 45, 33, &rng);
  std::vector<int8_t> q(a.q);
  q.insert(q.end(), b.q.begin(), b.q.end());
  std::vector<float> s(a.scale);
  s.insert(s.end(), b.scale.begin(), b.scale.end());
  const QWeight stacked =
      QWeight::PackStacked({a.q.data(), b.q.data()}, {a.scale.data(), b.scale.data()}, {70, 33}, 45);
  const QWeight whole = QWeight::PackStacked({q.data()}, {s.data()}, {103}, 45);
  ASSERT_EQ(stacked.panels(), whole.panels());
  for (int p = 0; p < whole.panels(); ++p) {
    ASSERT_EQ(std::memcmp(stacked.panel(p), whole.panel(p),
                          static_cast<size_t>(whole.PanelWidth(p)) * 4 * whole.quads()),
              0);
  }
  EXPECT_EQ(std::memcmp(stacked.scales(), whole.scales(), sizeof(float) * whole.panels() * kQgemmPanel), 0);
  EXPECT_EQ(
      std::memcmp(stacked.shift_sums(), whole.shift_sums(), sizeof(int32_t) * whole.panels() * kQgemmPanel),
      0);
}

// Linear on an int8 PackedWeight: the same bits on 1 and 2 threads, and a row's value does not
// depend on the rows beside it
TEST(QgemmTest, ThreadedLinearAndSingleRowsGiveTheSameBits) {
  std::mt19937 rng(11);
  const Problem p = Make(91, 768, 300, &rng);
  const PackedWeight w = PackedWeight::PackInt8Stacked({p.q.data()}, {p.scale.data()}, {p.out}, p.in);
  ASSERT_TRUE(w.int8());
  GemmContext ctx;
  auto run = [&](int threads, int rows, int row0) {
    SetModelThreads(threads);
    ReserveLinear(rows, w, &ctx);
    std::vector<float> y(static_cast<size_t>(rows) * p.ldy, -7.0f);
    Linear(rows, p.x.data() + static_cast<size_t>(row0) * p.ldx, static_cast<int>(p.ldx), w, p.bias.data(),
           y.data(), static_cast<int>(p.ldy), &ctx);
    return y;
  };
  const std::vector<float> one = run(1, p.rows, 0), two = run(2, p.rows, 0);
  EXPECT_EQ(std::memcmp(one.data(), two.data(), sizeof(float) * one.size()), 0);
  for (int r : {0, 5, 90}) {
    const std::vector<float> alone = run(2, 1, r);
    EXPECT_EQ(std::memcmp(alone.data(), one.data() + static_cast<size_t>(r) * p.ldy, sizeof(float) * p.out),
              0)
        << "row " << r;
  }
  SetModelThreads(1);
}

}  // namespace
}  // namespace embert::model
