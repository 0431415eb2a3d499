#include "embert/sim/mask.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

namespace embert::sim {
namespace {

using ::testing::HasSubstr;

InstanceMap SmallMap(int w, int h) {
  InstanceMap m;
  m.width = w;
  m.height = h;
  m.handles.assign(static_cast<size_t>(w) * h, kNoObject);
  return m;
}

PixelMask SmallMask(int w, int h) {
  PixelMask m;
  m.width = w;
  m.height = h;
  m.bits.assign(static_cast<size_t>(w) * h, 0);
  return m;
}

TEST(MaskRunsTest, DecodesAlfredPairs) {
  auto mask = DecodeMaskPairs({0, 3, 10, 2}, 4, 4);
  ASSERT_TRUE(mask.ok()) << mask.status();
  EXPECT_EQ(mask->Count(), 5);
  EXPECT_EQ(mask->bits[0], 1);
  EXPECT_EQ(mask->bits[2], 1);
  EXPECT_EQ(mask->bits[3], 0);
  EXPECT_EQ(mask->bits[10], 1);
  EXPECT_EQ(mask->bits[11], 1);
  EXPECT_EQ(mask->bits[12], 0);
}

TEST(MaskRunsTest, EncodeIsInverseOfDecode) {
  PixelMask m = SmallMask(300, 300);
  for (int i = 0; i < 300 * 300; i += 7) m.bits[i] = (i / 7) % 3 != 0;
  const auto runs = EncodeMaskRuns(m);
  auto back = DecodeMaskRuns(runs);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->bits, m.bits);
}

TEST(MaskRunsTest, EncodesMaximalRuns) {
  PixelMask m = SmallMask(3, 2);
  m.bits = {1, 1, 0, 0, 1, 1};
  const auto runs = EncodeMaskRuns(m);
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[0].start, 0);
  EXPECT_EQ(runs[0].length, 2);
  EXPECT_EQ(runs[1].start, 4);
  EXPECT_EQ(runs[1].length, 2);
}

TEST(MaskRunsTest, EmptyListIsEmptyMask) {
  auto mask = DecodeMaskRuns({});
  ASSERT_TRUE(mask.ok());
  EXPECT_EQ(mask->Count(), 0);
  EXPECT_EQ(mask->bits.size(), 300u * 300u);
}

TEST(MaskRunsTest, RejectsOddPairs) {
  auto mask = DecodeMaskPairs({1, 2, 3});
  ASSERT_FALSE(mask.ok());
  EXPECT_THAT(std::string(mask.status().message()), HasSubstr("pairs"));
}

TEST(MaskRunsTest, RejectsUnsortedAndOverlapping) {
  auto unsorted = DecodeMaskRuns({{10, 2}, {5, 1}});
  ASSERT_FALSE(unsorted.ok());
  EXPECT_THAT(std::string(unsorted.status().message()), HasSubstr("run 1"));
  auto overlap = DecodeMaskRuns({{10, 5}, {12, 1}});
  ASSERT_FALSE(overlap.ok());
  EXPECT_THAT(std::string(overlap.status().message()), HasSubstr("before the end 15"));
}

TEST(MaskRunsTest, RejectsOutOfBoundsAndEmptyRuns) {
  EXPECT_FALSE(DecodeMaskRuns({{89999, 2}}).ok());
  EXPECT_FALSE(DecodeMaskRuns({{90000, 1}}).ok());
  EXPECT_FALSE(DecodeMaskRuns({{-1, 1}}).ok());
  EXPECT_FALSE(DecodeMaskRuns({{5, 0}}).ok());
  EXPECT_FALSE(DecodeMaskRuns({{0, INT64_MAX}}).ok());
  EXPECT_TRUE(DecodeMaskRuns({{89999, 1}}).ok());
  EXPECT_FALSE(DecodeMaskRuns({}, 0, 5).ok());
}

TEST(ResolveMaskTargetTest, PicksHighestIou) {
  InstanceMap inst = SmallMap(10, 1);
  // object 1 covers pixels 0..5, object 2 covers 6..7
  for (int i = 0; i < 6; ++i) inst.handles[i] = 1;
  inst.handles[6] = inst.handles[7] = 2;
  PixelMask mask = SmallMask(10, 1);
  // mask = pixels 4..7: IoU(1) = 2/8, IoU(2) = 2/4
  for (int i = 4; i < 8; ++i) mask.bits[i] = 1;
  auto t = ResolveMaskTarget(inst, mask, [](ObjectHandle) { return true; });
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(t->handle, 2u);
  EXPECT_DOUBLE_EQ(t->iou, 0.5);
}

TEST(ResolveMaskTargetTest, ExcludesIneligibleObjects) {
  InstanceMap inst = SmallMap(10, 1);
  for (int i = 0; i < 6; ++i) inst.handles[i] = 1;
  inst.handles[6] = inst.handles[7] = 2;
  PixelMask mask = SmallMask(10, 1);
  for (int i = 4; i < 8; ++i) mask.bits[i] = 1;
  // the held object (2) is excluded, so 1 wins with IoU 2/8
  auto t = ResolveMaskTarget(inst, mask, [](ObjectHandle h) { return h != 2; });
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t->handle, 1u);
  EXPECT_DOUBLE_EQ(t->iou, 0.25);
}

TEST(ResolveMaskTargetTest, TiesGoToSmallerHandle) {
  InstanceMap inst = SmallMap(4, 1);
  inst.handles = {7, 7, 3, 3};
  PixelMask mask = SmallMask(4, 1);
  mask.bits = {0, 1, 1, 0};
  auto t = ResolveMaskTarget(inst, mask, [](ObjectHandle) { return true; });
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t->handle, 3u);
}

TEST(ResolveMaskTargetTest, NotFoundOnBackgroundAndSizeMismatch) {
  InstanceMap inst = SmallMap(4, 1);
  inst.handles = {1, 0, 0, 0};
  PixelMask mask = SmallMask(4, 1);
  mask.bits = {0, 1, 1, 0};
  auto none = ResolveMaskTarget(inst, mask, [](ObjectHandle) { return true; });
  EXPECT_EQ(none.status().code(), absl::StatusCode::kNotFound);
  PixelMask wrong = SmallMask(2, 2);
  auto bad = ResolveMaskTarget(inst, wrong, [](ObjectHandle) { return true; });
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(MaskOfObjectTest, SelectsOneHandle) {
  InstanceMap inst = SmallMap(4, 1);
  inst.handles = {1, 2, 2, 0};
  const PixelMask m = MaskOfObject(inst, 2);
  EXPECT_EQ(m.Count(), 2);
  EXPECT_EQ(m.bits[1], 1);
}

}  // namespace
}  // namespace embert::sim
