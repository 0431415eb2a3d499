#include "embert/sim/render/perception.h"

#include <cmath>
#include <numeric>

#include "embert/sim/render/panorama.h"
#include "gtest/gtest.h"

namespace embert::sim::render {
namespace {

// a synthetic view: rectangles of given handles and colours on black
struct Rect {
  ObjectHandle handle;
  int x1, y1, x2, y2;
  uint8_t r, g, b;
};
RenderedView Synthetic(const std::vector<Rect>& rects) {
  RenderedView v;
  v.width = kFrameWidth;
  v.height = kFrameHeight;
  v.rgb.assign(300 * 300 * 3, 0);
  v.instances.handles.assign(300 * 300, 0);
  for (const Rect& r : rects) {
    for (int y = r.y1; y <= r.y2; ++y) {
      for (int x = r.x1; x <= r.x2; ++x) {
        const size_t p = static_cast<size_t>(y) * 300 + x;
        v.instances.handles[p] = r.handle;
        v.rgb[3 * p] = r.r;
        v.rgb[3 * p + 1] = r.g;
        v.rgb[3 * p + 2] = r.b;
      }
    }
  }
  return v;
}

TEST(Perception, BoxesAreasAndLargestFirst) {
  RenderedView v = Synthetic(
      {{5, 10, 20, 29, 39, 200, 0, 0}, {9, 100, 100, 199, 149, 0, 200, 0}, {2, 250, 0, 299, 9, 0, 0, 200}});
  Perception p;
  std::vector<Detection> dets;
  ASSERT_TRUE(p.Detect(v, 36, &dets).ok());
  ASSERT_EQ(dets.size(), 3u);
  EXPECT_EQ(dets[0].label_handle, 9u);
  EXPECT_EQ(dets[0].box, (std::array<int, 4>{100, 100, 199, 149}));
  EXPECT_EQ(dets[0].area, 100 * 50);
  EXPECT_EQ(dets[1].label_handle, 2u);
  EXPECT_EQ(dets[2].label_handle, 5u);
  EXPECT_EQ(dets[2].area, 20 * 20);
  ASSERT_TRUE(p.Detect(v, 2, &dets).ok());
  EXPECT_EQ(dets.size(), 2u);
}

TEST(Perception, MasksAreAlfredRunsEqualToTheFullFrameEncoder) {
  // an L shape touching the right edge, so runs continue across rows
  RenderedView v =
      Synthetic({{3, 280, 5, 299, 8, 10, 10, 10}, {3, 0, 6, 4, 9, 10, 10, 10}, {4, 50, 50, 60, 70, 1, 2, 3}});
  Perception p;
  std::vector<Detection> dets;
  ASSERT_TRUE(p.Detect(v, 36, &dets).ok());
  for (const Detection& d : dets) {
    const std::vector<MaskRun> full = EncodeMaskRuns(MaskOfObject(v.instances, d.label_handle));
    ASSERT_EQ(d.mask.size(), full.size()) << d.label_handle;
    for (size_t i = 0; i < full.size(); ++i) {
      EXPECT_EQ(d.mask[i].start, full[i].start);
      EXPECT_EQ(d.mask[i].length, full[i].length);
    }
    absl::StatusOr<PixelMask> back = DecodeMaskRuns(d.mask);
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(back->Count(), d.area);
  }
}

TEST(Perception, FeaturesIgnoreTheHandleAndFollowThePixels) {
  Perception p;
  std::vector<Detection> a, b, c;
  ASSERT_TRUE(p.Detect(Synthetic({{1, 40, 40, 90, 120, 200, 30, 30}}), 36, &a).ok());
  ASSERT_TRUE(p.Detect(Synthetic({{777, 40, 40, 90, 120, 200, 30, 30}}), 36, &b).ok());
  ASSERT_TRUE(p.Detect(Synthetic({{1, 40, 40, 90, 120, 30, 30, 200}}), 36, &c).ok());
  EXPECT_EQ(a[0].features, b[0].features);
  EXPECT_NE(a[0].features, c[0].features);
  // the colour histogram sums to one; box geometry is filled
  const float hist =
      std::accumulate(a[0].features.begin() + kFeatHsv, a[0].features.begin() + kFeatHsv + 96, 0.0f);
  EXPECT_NEAR(hist, 1.0f, 1e-5f);
  EXPECT_NEAR(a[0].features[kFeatBox + 2], 1.0f, 1e-6f);  // a full rectangle
  for (float f : a[0].features) EXPECT_TRUE(std::isfinite(f));
}

TEST(Perception, MismatchedBuffersAreRefused) {
  RenderedView v = Synthetic({});
  v.rgb.resize(10);
  Perception p;
  std::vector<Detection> dets;
  EXPECT_EQ(p.Detect(v, 36, &dets).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(p.Detect(Synthetic({}), -1, &dets).code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace embert::sim::render
