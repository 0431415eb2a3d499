// The row kernels' exp (model/src/ops.h) on the edges of its domain. NaN
// reached it from a restored session whose memory held one (the session_log
// fuzz target): the float-to-int conversion of NaN was undefined behaviour
// (UBSan: "-nan is outside the range of representable values of type 'int'").
#include <cmath>

#include <gtest/gtest.h>

#include "ops.h"

namespace embert::model {
namespace {

TEST(FastExpNonPositive, MatchesExpAndKeepsNaN) {
  for (float x : {0.0f, -0.5f, -1.0f, -10.0f, -80.0f}) {
    EXPECT_NEAR(FastExpNonPositive(x), std::exp(x), 1e-6f * std::exp(x)) << x;
  }
  EXPECT_EQ(FastExpNonPositive(-100.0f), 0.0f);
  EXPECT_EQ(FastExpNonPositive(-INFINITY), 0.0f);
  EXPECT_TRUE(std::isnan(FastExpNonPositive(std::nanf(""))));
}

TEST(SoftmaxRows, ANaNInARowGivesNaNNotANumber) {
  float row[3] = {0.5f, std::nanf(""), -1.0f};
  SoftmaxRows(1, 3, row, 3);
  EXPECT_TRUE(std::isnan(row[1]));
  float clean[3] = {0.5f, -INFINITY, -1.0f};
  SoftmaxRows(1, 3, clean, 3);
  EXPECT_EQ(clean[1], 0.0f);
  EXPECT_NEAR(clean[0] + clean[2], 1.0f, 1e-6f);
}

}  // namespace
}  // namespace embert::model
