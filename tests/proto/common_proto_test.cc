#include <gtest/gtest.h>

#include "embert/v1/common.pb.h"

namespace embert::v1 {
namespace {

TEST(CommonProtoTest, PanoramaRoundTripsThroughWireFormat) {
  Panorama p;
  p.set_agent_yaw_deg(90);
  p.set_camera_horizon_deg(30);
  for (int v = 0; v < 4; ++v) {
    Detection* d = p.add_views()->add_detections();
    d->mutable_box()->set_x2(10.0f * (v + 1));
    d->set_score(0.5f);
    d->mutable_mask()->add_rle(v * 300);
    d->mutable_mask()->add_rle(7);
    d->add_features(1.25f);
  }
  Panorama back;
  ASSERT_TRUE(back.ParseFromString(p.SerializeAsString()));
  ASSERT_EQ(back.views_size(), 4);
  EXPECT_EQ(back.views(2).detections(0).box().x2(), 30.0f);
  EXPECT_EQ(back.views(3).detections(0).mask().rle(0), 900u);
  EXPECT_EQ(back.camera_horizon_deg(), 30.0f);
  EXPECT_EQ(Action_Name(ACTION_TOGGLE_OBJECT_ON), "ACTION_TOGGLE_OBJECT_ON");
}

}  // namespace
}  // namespace embert::v1
