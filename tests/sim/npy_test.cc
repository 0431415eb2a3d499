#include "embert/sim/npy.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>

namespace embert::sim {
namespace {

using ::testing::HasSubstr;

std::string MakeNpy(absl::string_view descr, absl::string_view shape, absl::string_view payload) {
  std::string header = "{'descr': '" + std::string(descr) +
                       "', 'fortran_order': False, 'shape': " + std::string(shape) + ", }";
  while ((10 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string out = "\x93NUMPY";
  out += '\x01';
  out += '\x00';
  out += static_cast<char>(header.size() & 0xff);
  out += static_cast<char>(header.size() >> 8);
  return out + header + std::string(payload);
}

TEST(NpyTest, ParsesFloat64Matrix) {
  const double v[6] = {0.25, -1.5, 2.0, 3.0, 4.75, 5.0};
  std::string payload(reinterpret_cast<const char*>(v), sizeof(v));
  auto a = ParseNpy(MakeNpy("<f8", "(3, 2)", payload));
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(a->shape, (std::vector<int64_t>{3, 2}));
  EXPECT_EQ(a->values[1], -1.5);
  EXPECT_EQ(a->values[4], 4.75);
}

TEST(NpyTest, RefusesBadInputWithReason) {
  EXPECT_THAT(ParseNpy("not numpy").status().message(), HasSubstr("magic"));
  EXPECT_THAT(ParseNpy(MakeNpy(">f8", "(1,)", std::string(8, '\0'))).status().message(), HasSubstr("'>f8'"));
  EXPECT_THAT(ParseNpy(MakeNpy("<f8", "(3,)", std::string(16, '\0'))).status().message(),
              HasSubstr("payload is 16 bytes"));
  EXPECT_THAT(ParseNpy(MakeNpy("<f8", "(99999999999, 99999999999)", "")).status().message(),
              HasSubstr("larger than"));
  EXPECT_THAT(ParseNpy(MakeNpy("<f8", "(-1,)", "")).status().message(), HasSubstr("bad shape"));
  std::string truncated = MakeNpy("<f8", "(1,)", std::string(8, '\0')).substr(0, 20);
  EXPECT_THAT(ParseNpy(truncated).status().message(), HasSubstr("exceeds file size"));
}

TEST(NpyTest, ReadsRealAlfredLayout) {
  const std::string path = std::string(EMBERT_ALFRED_DIR) + "/layouts/FloorPlan1-layout.npy";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "ALFRED data not prepared: " << path;
  auto a = ReadNpyFile(path);
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_EQ(a->shape.size(), 2u);
  EXPECT_EQ(a->shape[1], 2);
  EXPECT_GT(a->shape[0], 50);
  // reachable points lie on the 0.25 m grid
  for (double v : a->values) EXPECT_NEAR(std::remainder(v, 0.25), 0.0, 1e-6);
}

}  // namespace
}  // namespace embert::sim
