#include "embert/model/safetensors.h"

#include <cmath>
#include <cstring>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace embert::model {
namespace {

using ::testing::HasSubstr;

// a file from header text and data bytes, with the 8-byte size prefix
std::string File(const std::string& header, const std::string& data, uint64_t size_field = UINT64_MAX) {
  const uint64_t n = size_field == UINT64_MAX ? header.size() : size_field;
  std::string out(8, '\0');
  for (int i = 0; i < 8; ++i) out[i] = static_cast<char>((n >> (8 * i)) & 0xff);
  return out + header + data;
}

std::string Error(const std::string& bytes) {
  auto f = SafetensorsFile::FromBytes(bytes);
  EXPECT_FALSE(f.ok());
  return f.ok() ? "" : std::string(f.status().message());
}

TEST(SafetensorsTest, WriterRoundTripsAllDtypes) {
  SafetensorsWriter w;
  const std::vector<float> a = {1.5f, -2.0f, 3.25f, 0.0f, 1e-3f, 65504.0f};
  w.Add("a", {2, 3}, a);
  std::string half, bf;
  for (float v : a) {
    const uint16_t h = FloatToHalf(v);
    half.append(reinterpret_cast<const char*>(&h), 2);
    uint32_t bits;
    std::memcpy(&bits, &v, 4);
    const uint16_t b = static_cast<uint16_t>(bits >> 16);
    bf.append(reinterpret_cast<const char*>(&b), 2);
  }
  w.AddRaw("b.half", DType::kF16, {6}, half);
  w.AddRaw("c.bf16", DType::kBF16, {3, 2}, bf);
  w.AddRaw("empty", DType::kF32, {0, 4}, "");
  w.SetMetadata("format", "pt");
  auto f = SafetensorsFile::FromBytes(w.Serialize());
  ASSERT_TRUE(f.ok()) << f.status();
  ASSERT_EQ((*f)->tensors().size(), 4u);
  EXPECT_EQ((*f)->metadata().at("format"), "pt");
  EXPECT_EQ(*(*f)->ReadFloat("a"), a);
  auto h = (*f)->ReadFloat("b.half");
  auto b = (*f)->ReadFloat("c.bf16");
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_NEAR((*h)[i], a[i], std::fabs(a[i]) * 1e-3 + 1e-6);
    EXPECT_NEAR((*b)[i], a[i], std::fabs(a[i]) * 1e-2 + 1e-6);
  }
  EXPECT_EQ((*f)->Find("c.bf16")->shape, (std::vector<int64_t>{3, 2}));
  EXPECT_EQ((*f)->Find("missing"), nullptr);
  EXPECT_EQ((*f)->ReadFloat("missing").status().code(), absl::StatusCode::kNotFound);
}

TEST(SafetensorsTest, HalfConversionEdgeCases) {
  EXPECT_EQ(HalfToFloat(0x3C00), 1.0f);
  EXPECT_EQ(HalfToFloat(0xC000), -2.0f);
  EXPECT_EQ(HalfToFloat(0x0001), std::ldexp(1.0f, -24));  // smallest subnormal
  EXPECT_TRUE(std::isinf(HalfToFloat(0x7C00)));
  EXPECT_TRUE(std::isnan(HalfToFloat(0x7E00)));
  EXPECT_EQ(FloatToHalf(1.0f), 0x3C00);
  EXPECT_EQ(FloatToHalf(1e6f), 0x7C00);
  for (uint16_t h : {0x0001, 0x03FF, 0x0400, 0x3555, 0x7BFF, 0xBC00})
    EXPECT_EQ(FloatToHalf(HalfToFloat(h)), h);
}

TEST(SafetensorsTest, RefusesTruncatedFiles) {
  EXPECT_THAT(Error("abc"), HasSubstr("shorter than the 8-byte header size"));
  const std::string ok =
      File(R"({"t":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})", std::string(8, '\0'));
  EXPECT_TRUE(SafetensorsFile::FromBytes(ok).ok());
  EXPECT_THAT(Error(ok.substr(0, ok.size() - 1)), HasSubstr("outside the data buffer"));
  EXPECT_THAT(Error(ok.substr(0, 20)), HasSubstr("exceeds the file"));
}

TEST(SafetensorsTest, RefusesHugeHeaderSizes) {
  EXPECT_THAT(Error(File("{}", "", 1ull << 40)), HasSubstr("exceeds the limit"));
  EXPECT_THAT(Error(File("{}", "", UINT64_MAX - 1)), HasSubstr("exceeds the limit"));
  EXPECT_THAT(Error(File("{}", "", 1000)), HasSubstr("exceeds the file"));
}

TEST(SafetensorsTest, RefusesBadHeaders) {
  EXPECT_THAT(Error(File("[1,2]", "")), HasSubstr("JSON object"));
  EXPECT_THAT(Error(File("{\"a\":", "")), HasSubstr("JSON object"));
  EXPECT_THAT(Error(File(R"({"t":{"dtype":"F32","shape":[2]}})", "")), HasSubstr("tensor 't'"));
  EXPECT_THAT(Error(File(R"({"t":{"dtype":"F32","shape":[-2],"data_offsets":[0,8]}})", std::string(8, 0))),
              HasSubstr("non-negative"));
  EXPECT_THAT(Error(File(R"({"__metadata__":{"a":1}})", "")), HasSubstr("must be a string"));
}

TEST(SafetensorsTest, RefusesWrongDtypes) {
  EXPECT_THAT(Error(File(R"({"t":{"dtype":"F64","shape":[1],"data_offsets":[0,8]}})", std::string(8, 0))),
              HasSubstr("tensor 't': dtype 'F64' is not supported"));
  EXPECT_THAT(Error(File(R"({"t":{"dtype":"I64","shape":[1],"data_offsets":[0,8]}})", std::string(8, 0))),
              HasSubstr("dtype 'I64'"));
}

TEST(SafetensorsTest, RefusesShapeByteMismatch) {
  EXPECT_THAT(Error(File(R"({"t":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})", std::string(8, 0))),
              HasSubstr("tensor 't': 8 bytes for a shape that needs 12"));
  // a shape whose product overflows is refused, not wrapped
  EXPECT_THAT(
      Error(File(R"({"t":{"dtype":"F32","shape":[4294967296,4294967296,16],"data_offsets":[0,0]}})", "")),
      HasSubstr("larger than the data buffer"));
}

TEST(SafetensorsTest, RefusesOffsetsOutsideAndOverlapping) {
  EXPECT_THAT(Error(File(R"({"t":{"dtype":"F32","shape":[2],"data_offsets":[8,16]}})", std::string(8, 0))),
              HasSubstr("outside the data buffer"));
  EXPECT_THAT(Error(File(R"({"t":{"dtype":"F32","shape":[0],"data_offsets":[8,4]}})", std::string(8, 0))),
              HasSubstr("outside the data buffer"));
  EXPECT_THAT(Error(File(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},)"
                         R"("b":{"dtype":"F32","shape":[2],"data_offsets":[4,12]}})",
                         std::string(12, 0))),
              HasSubstr("'a' and 'b' overlap"));
}

TEST(SafetensorsTest, OpenMapsFilesAndNamesThePath) {
  SafetensorsWriter w;
  const std::vector<float> v = {1, 2, 3};
  w.Add("x", {3}, v);
  const std::string path = ::testing::TempDir() + "/st_open.safetensors";
  ASSERT_TRUE(w.Write(path).ok());
  auto f = SafetensorsFile::Open(path);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ(*(*f)->ReadFloat("x"), v);
  EXPECT_EQ(SafetensorsFile::Open(path + ".missing").status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace embert::model
