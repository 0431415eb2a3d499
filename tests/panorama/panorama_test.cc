#include "embert/panorama/panorama.h"

#include <gtest/gtest.h>

#include <random>

#include "embert/client/random_panorama.h"

namespace embert::panorama {
namespace {

TEST(PanoramaTest, AWireBoxEndsOnePastItsLastPixel) {
  v1::Box box;
  WireBoxFromPixels(7, 3, 7, 3, &box);  // the single pixel (7, 3)
  EXPECT_EQ(box.x1(), 7.0f);
  EXPECT_EQ(box.y1(), 3.0f);
  EXPECT_EQ(box.x2(), 8.0f);
  EXPECT_EQ(box.y2(), 4.0f);
  WireBoxFromPixels(0, 0, 299, 149, &box);  // the top half of a 300 x 300 frame
  EXPECT_EQ(box.x2() - box.x1(), 300.0f);
  EXPECT_EQ(box.y2() - box.y1(), 150.0f);
}

TEST(PanoramaTest, FitKeepsTheFirstDetectionsOfEachViewAndDropsFramesAndLabels) {
  std::mt19937_64 rng(5);
  client::PanoramaShape shape;
  shape.feature_dim = 4;
  v1::Panorama p = client::RandomPanorama(shape, rng, /*full=*/true);
  for (v1::PanoramaView& view : *p.mutable_views()) {
    view.set_png("frame");
    for (v1::Detection& d : *view.mutable_detections()) d.mutable_label()->set_object_class("Apple");
  }
  const v1::Panorama before = p;
  FitPanorama({5, 0, 18, 100}, &p);
  const int kept[4] = {5, 0, 18, 18};
  for (int v = 0; v < 4; ++v) {
    const v1::PanoramaView& view = p.views(v);
    EXPECT_TRUE(view.png().empty());
    ASSERT_EQ(view.detections_size(), kept[v]) << "view " << v;
    for (int d = 0; d < kept[v]; ++d) {
      EXPECT_FALSE(view.detections(d).has_label());
      EXPECT_EQ(view.detections(d).score(), before.views(v).detections(d).score());
      EXPECT_EQ(view.detections(d).box().x2(), before.views(v).detections(d).box().x2());
    }
  }
}

TEST(PanoramaTest, PanoramaBecomesStepInputWithoutCopyingFeatures) {
  std::mt19937_64 rng(3);
  client::PanoramaShape shape;
  shape.feature_dim = 5;
  v1::Panorama p = client::RandomPanorama(shape, rng);
  PanoramaInput in;
  PanoramaToStepInput(p, &in);
  EXPECT_EQ(in.input.agent_yaw_deg, p.agent_yaw_deg());
  EXPECT_EQ(in.input.camera_horizon_deg, p.camera_horizon_deg());
  for (int v = 0; v < 4; ++v) {
    ASSERT_EQ(in.input.views[v].detections.size(), static_cast<size_t>(p.views(v).detections_size()));
    for (int d = 0; d < p.views(v).detections_size(); ++d) {
      const model::DetectionInput& di = in.input.views[v].detections[d];
      const v1::Detection& src = p.views(v).detections(d);
      EXPECT_EQ(di.x1, src.box().x1());
      EXPECT_EQ(di.y1, src.box().y1());
      EXPECT_EQ(di.x2, src.box().x2());
      EXPECT_EQ(di.y2, src.box().y2());
      EXPECT_EQ(di.score, src.score());
      EXPECT_EQ(di.features, src.features().data());
    }
  }
  // a second, smaller panorama reuses the vectors and leaves no stale rows
  v1::Panorama smaller = p;
  FitPanorama({1, 1, 1, 1}, &smaller);
  PanoramaToStepInput(smaller, &in);
  for (int v = 0; v < 4; ++v) {
    EXPECT_EQ(in.input.views[v].detections.size(), static_cast<size_t>(smaller.views(v).detections_size()));
  }
}

}  // namespace
}  // namespace embert::panorama
