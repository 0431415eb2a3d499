#include "embert/sim/render/panorama_cache.h"

#include "gtest/gtest.h"
#include "shared_renderer.h"

namespace embert::sim::render {
namespace {

RenderInstance Make(uint32_t handle, const char* cls, std::array<float, 3> center, float size) {
  RenderInstance inst;
  inst.handle = handle;
  inst.class_name = cls;
  inst.center = center;
  inst.extents = {size, size, size};
  return inst;
}

// a floor, 30 books on a grid towards +x (more than a side view keeps) and a few towards +z
RenderScene Shelf() {
  RenderScene scene;
  RenderInstance floor = Make(0, "Floor", {0, -0.05f, 0}, 1);
  floor.extents = {10, 0.1f, 10};
  scene.instances.push_back(floor);
  uint32_t handle = 1;
  for (int row = 0; row < 5; ++row) {
    for (int col = 0; col < 6; ++col) {
      scene.instances.push_back(Make(handle++, "Book", {2.5f, 0.9f + 0.3f * row, -0.9f + 0.36f * col}, 0.2f));
    }
  }
  for (int k = 0; k < 4; ++k)
    scene.instances.push_back(Make(handle++, "Apple", {-0.6f + 0.4f * k, 1.2f, 2}, 0.15f));
  return scene;
}

void ExpectSameView(const PanoramaView& a, const PanoramaView& b, int v) {
  EXPECT_EQ(a.frame.rgb, b.frame.rgb) << "view " << v;
  EXPECT_EQ(a.frame.instances.handles, b.frame.instances.handles) << "view " << v;
  ASSERT_EQ(a.detections.size(), b.detections.size()) << "view " << v;
  for (size_t k = 0; k < a.detections.size(); ++k) {
    const Detection &x = a.detections[k], &y = b.detections[k];
    EXPECT_EQ(x.box, y.box) << "view " << v << " detection " << k;
    EXPECT_EQ(x.area, y.area);
    EXPECT_EQ(x.features, y.features) << "view " << v << " detection " << k;
    EXPECT_EQ(x.label_handle, y.label_handle);
    EXPECT_EQ(x.label_class, y.label_class);
    ASSERT_EQ(x.mask.size(), y.mask.size());
    for (size_t r = 0; r < x.mask.size(); ++r) {
      EXPECT_EQ(x.mask[r].start, y.mask[r].start);
      EXPECT_EQ(x.mask[r].length, y.mask[r].length);
    }
  }
}

struct Step {
  const char* what;
  RenderScene scene;
  CameraPose camera;
  int reused;  // views the cache should take over
};

TEST(PanoramaCache, EqualsAFreshRenderThroughTurnsMovesAndChanges) {
  Renderer& renderer = SharedRenderer();
  Perception perception;
  RenderScene scene = Shelf();
  CameraPose cam;
  std::vector<Step> steps;
  steps.push_back({"start", scene, cam, 0});
  steps.push_back({"nothing changed", scene, cam, 4});
  cam.yaw_deg = 90;  // the shelf's side view becomes the front: it needs 36 detections, not 18
  steps.push_back({"turn right", scene, cam, 4});
  cam.yaw_deg = 0;
  steps.push_back({"turn left", scene, cam, 4});
  cam.yaw_deg = 270;
  steps.push_back({"turn left again", scene, cam, 4});
  cam.horizon_deg = 30;
  steps.push_back({"look down", scene, cam, 0});
  cam.z = 0.25f;
  steps.push_back({"move", scene, cam, 0});
  scene.instances[3].center[1] += 0.01f;
  steps.push_back({"an object moved", scene, cam, 0});
  PanoramaCache cache;
  Panorama fresh;
  for (const Step& s : steps) {
    SCOPED_TRACE(s.what);
    ASSERT_TRUE(cache.Update(renderer, perception, s.scene, s.camera).ok());
    ASSERT_TRUE(RenderPanorama(renderer, perception, s.scene, s.camera, &fresh).ok());
    EXPECT_EQ(cache.reused_views(), s.reused);
    for (int v = 0; v < kPanoramaViews; ++v) ExpectSameView(cache.panorama().views[v], fresh.views[v], v);
  }
  // the turn right really exercised the refill: the shelf in front shows more than a side keeps
  ASSERT_TRUE(RenderPanorama(renderer, perception, steps[2].scene, steps[2].camera, &fresh).ok());
  EXPECT_GT(static_cast<int>(fresh.views[0].detections.size()), kMaxSideDetections);
}

TEST(PanoramaCache, ClearForgetsTheLastPanorama) {
  Perception perception;
  PanoramaCache cache;
  const RenderScene scene = Shelf();
  ASSERT_TRUE(cache.Update(SharedRenderer(), perception, scene, CameraPose{}).ok());
  cache.Clear();
  ASSERT_TRUE(cache.Update(SharedRenderer(), perception, scene, CameraPose{}).ok());
  EXPECT_EQ(cache.reused_views(), 0);
}

TEST(PanoramaCache, SameSceneComparesEveryFieldBitForBit) {
  const RenderScene a = Shelf();
  EXPECT_TRUE(SameScene(a, a));
  RenderScene b = a;
  b.instances[5].open_fraction = 0.5f;
  EXPECT_FALSE(SameScene(a, b));
  b = a;
  b.instances[0].center[0] = -0.0f;  // draws the same, but "same" here means same bits
  EXPECT_FALSE(SameScene(a, b));
  b = a;
  b.instances.pop_back();
  EXPECT_FALSE(SameScene(a, b));
  CameraPose c;
  CameraPose d = c;
  EXPECT_TRUE(SameCamera(c, d));
  d.horizon_deg = 15;
  EXPECT_FALSE(SameCamera(c, d));
}

}  // namespace
}  // namespace embert::sim::render
