#include "embert/sim/render/renderer.h"

#include <algorithm>
#include <cmath>

#include "embert/sim/render/camera.h"
#include "gtest/gtest.h"
#include "shared_renderer.h"

namespace embert::sim::render {
namespace {

RenderScene Room() {
  RenderScene scene;
  RenderInstance floor;
  floor.class_name = "Floor";
  floor.center = {0, -0.05f, 0};
  floor.extents = {10, 0.1f, 10};
  scene.instances.push_back(floor);
  return scene;
}

RenderInstance Make(uint32_t handle, const char* cls, Vec3f center, Vec3f extents, float yaw = 0) {
  RenderInstance inst;
  inst.handle = handle;
  inst.class_name = cls;
  inst.center = center;
  inst.extents = extents;
  inst.yaw_deg = yaw;
  return inst;
}

struct Box {
  int x1 = 1 << 20, y1 = 1 << 20, x2 = -1, y2 = -1, area = 0;
};
Box BoxOf(const RenderedView& view, uint32_t handle) {
  Box b;
  for (int y = 0; y < view.height; ++y) {
    for (int x = 0; x < view.width; ++x) {
      if (view.instances.handles[y * view.width + x] != handle) continue;
      b.x1 = std::min(b.x1, x);
      b.y1 = std::min(b.y1, y);
      b.x2 = std::max(b.x2, x);
      b.y2 = std::max(b.y2, y);
      ++b.area;
    }
  }
  return b;
}

TEST(Renderer, ReportsItsContext) {
  const GlContext& gl = SharedRenderer().context();
  EXPECT_FALSE(gl.gl_renderer().empty());
  EXPECT_EQ(SharedRenderer().width(), kFrameWidth);
}

TEST(Renderer, ProjectedCentreShowsTheObject) {
  RenderScene scene = Room();
  scene.instances.push_back(Make(7, "Book", {0.4f, 1.0f, 2.0f}, {0.3f, 0.3f, 0.3f}, 30));
  for (float yaw : {0.0f, 90.0f, 200.0f}) {
    for (float horizon : {-30.0f, 0.0f, 30.0f}) {
      CameraPose cam;
      cam.yaw_deg = yaw;
      cam.horizon_deg = horizon;
      // put the book ahead of the camera along its yaw, 2 m away
      const CameraBasis b = BasisOf(cam);
      scene.instances[1].center = {cam.x + 2 * b.forward[0], cam.y + 2 * b.forward[1],
                                   cam.z + 2 * b.forward[2]};
      scene.instances[1].center[0] += 0.4f * b.right[0];
      scene.instances[1].center[2] += 0.4f * b.right[2];
      RenderedView view;
      ASSERT_TRUE(SharedRenderer().Render(scene, cam, &view).ok());
      auto px = ProjectToPixel(cam, scene.instances[1].center);
      ASSERT_TRUE(px.has_value());
      EXPECT_GT((*px)[0], 150.0f) << "right of centre";
      const int c = static_cast<int>((*px)[0]), r = static_cast<int>((*px)[1]);
      EXPECT_EQ(view.instances.handles[r * view.width + c], 7u) << yaw << " " << horizon;
    }
  }
}

TEST(Renderer, BoxMatchesProjectedExtentWithinTwoPixels) {
  RenderScene scene = Room();
  const RenderInstance book = Make(3, "Book", {-0.3f, 1.1f, 1.8f}, {0.5f, 0.4f, 0.3f}, 25);
  scene.instances.push_back(book);
  CameraPose cam;
  cam.horizon_deg = 15;
  RenderedView view;
  ASSERT_TRUE(SharedRenderer().Render(scene, cam, &view).ok());
  const Mat4 model = InstanceMatrix(book, cam);
  float lo[2] = {1e9f, 1e9f}, hi[2] = {-1e9f, -1e9f};
  for (int k = 0; k < 8; ++k) {
    const Vec3f corner = {k & 1 ? 0.5f : -0.5f, k & 2 ? 0.5f : -0.5f, k & 4 ? 0.5f : -0.5f};
    auto px = ProjectToPixel(cam, model.TransformPoint(corner));
    ASSERT_TRUE(px.has_value());
    for (int a = 0; a < 2; ++a) {
      lo[a] = std::min(lo[a], (*px)[a]);
      hi[a] = std::max(hi[a], (*px)[a]);
    }
  }
  const Box b = BoxOf(view, 3);
  ASSERT_GT(b.area, 100);
  EXPECT_NEAR(b.x1, lo[0], 2.0f);
  EXPECT_NEAR(b.y1, lo[1], 2.0f);
  EXPECT_NEAR(b.x2 + 1, hi[0], 2.0f);
  EXPECT_NEAR(b.y2 + 1, hi[1], 2.0f);
}

TEST(Renderer, ClosedFridgeHidesContentsOpenShowsThem) {
  RenderScene scene = Room();
  // fridge facing the camera (its front is local +z, the camera looks along +z)
  RenderInstance fridge = Make(1, "Fridge", {0, 0.9f, 2.2f}, {0.8f, 1.8f, 0.75f}, 180);
  scene.instances.push_back(fridge);
  scene.instances.push_back(Make(2, "Apple", {0, 1.2f, 2.2f}, {0.12f, 0.12f, 0.12f}));
  CameraPose cam;
  cam.horizon_deg = 15;
  RenderedView closed, open;
  ASSERT_TRUE(SharedRenderer().Render(scene, cam, &closed).ok());
  EXPECT_EQ(BoxOf(closed, 2).area, 0);
  EXPECT_GT(BoxOf(closed, 1).area, 1000);
  scene.instances[1].open_fraction = 1.0f;
  ASSERT_TRUE(SharedRenderer().Render(scene, cam, &open).ok());
  EXPECT_GT(BoxOf(open, 2).area, 20);
}

TEST(Renderer, IdenticalStateGivesIdenticalPixels) {
  RenderScene scene = Room();
  scene.instances.push_back(Make(4, "Mug", {0.2f, 1.0f, 1.5f}, {0.1f, 0.1f, 0.08f}, 10));
  scene.instances.push_back(Make(5, "Cabinet", {-0.6f, 0.4f, 2.0f}, {0.5f, 0.7f, 0.5f}, 180));
  scene.instances[2].open_fraction = 0.5f;
  CameraPose cam;
  cam.horizon_deg = 30;
  RenderedView a, b;
  ASSERT_TRUE(SharedRenderer().Render(scene, cam, &a).ok());
  ASSERT_TRUE(SharedRenderer().Render(scene, cam, &b).ok());
  EXPECT_EQ(a.rgb, b.rgb);
  EXPECT_EQ(a.instances.handles, b.instances.handles);
}

TEST(Renderer, HeldObjectStaysInFrontOfTheCamera) {
  RenderScene scene = Room();
  RenderInstance held = Make(9, "Apple", {0.0f, -0.15f, 0.45f}, {0.1f, 0.1f, 0.1f});
  held.camera_attached = true;
  scene.instances.push_back(held);
  for (float yaw : {0.0f, 90.0f, 180.0f}) {
    CameraPose cam;
    cam.yaw_deg = yaw;
    cam.x = 1.0f;
    RenderedView view;
    ASSERT_TRUE(SharedRenderer().Render(scene, cam, &view).ok());
    const Box b = BoxOf(view, 9);
    EXPECT_GT(b.area, 200);
    EXPECT_NEAR((b.x1 + b.x2) / 2.0, 150.0, 5.0);
    EXPECT_GT((b.y1 + b.y2) / 2.0, 150.0) << "below the centre";
  }
}

TEST(Renderer, UnknownClassIsAnError) {
  RenderScene scene = Room();
  scene.instances.push_back(Make(4, "NoSuchClass", {0, 1, 1}, {1, 1, 1}));
  RenderedView view;
  absl::Status s = SharedRenderer().Render(scene, CameraPose{}, &view);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("NoSuchClass"), std::string::npos);
}

TEST(Renderer, BadOptionsAreRefused) {
  RendererOptions opts;
  opts.width = 2;
  EXPECT_EQ(Renderer::Create(opts).status().code(), absl::StatusCode::kInvalidArgument);
  opts = RendererOptions{};
  opts.asset_dir = "/nonexistent/assets";
  EXPECT_EQ(Renderer::Create(opts).status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace embert::sim::render
