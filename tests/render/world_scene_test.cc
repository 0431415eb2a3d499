#include "embert/sim/render/world_scene.h"

#include <cmath>

#include "embert/sim/render/panorama.h"
#include "gtest/gtest.h"
#include "shared_renderer.h"

namespace embert::sim::render {
namespace {

// a small kitchen: a fridge ahead holding an apple, a counter with a mug to the right
SceneSpec Kitchen() {
  SceneSpec spec;
  spec.name = "test_kitchen";
  for (int gx = -4; gx <= 4; ++gx) {
    for (int gz = -4; gz <= 2; ++gz) spec.reachable.push_back({gx, gz});
  }
  ObjectSpec fridge;
  fridge.cls = ObjectClass::kFridge;
  fridge.id = "Fridge|0|0.9|1.2";
  fridge.center = {0, 0.9, 1.2};
  ObjectSpec apple;
  apple.cls = ObjectClass::kApple;
  apple.id = "Apple|0|1.0|1.2";
  apple.center = {0, 1.0, 1.2};
  apple.parent_id = fridge.id;
  ObjectSpec counter;
  counter.cls = ObjectClass::kCounterTop;
  counter.id = "CounterTop|1.6|0.9|0";
  counter.center = {1.6, 0.9, 0};
  counter.extents = {0.6, 0.06, 1.6};
  ObjectSpec mug;
  mug.cls = ObjectClass::kMug;
  mug.id = "Mug|1.5|0.98|0";
  mug.center = {1.5, 0.98, 0};
  mug.parent_id = counter.id;
  spec.objects = {fridge, apple, counter, mug};
  spec.agent.cell = {0, 0};
  spec.agent.yaw = 0;
  spec.agent.horizon = 15;
  return spec;
}

int64_t Pixels(const RenderedView& v, ObjectHandle h) { return MaskOfObject(v.instances, h).Count(); }

TEST(WorldScene, ClosedFridgeHidesTheAppleOpeningThroughItsMaskShowsIt) {
  auto world = World::Create(Kitchen());
  ASSERT_TRUE(world.ok()) << world.status();
  World& w = **world;
  const RoomGeometry room = BuildRoomGeometry(w, Kitchen().reachable);
  const ObjectHandle fridge = w.FindById("Fridge|0|0.9|1.2");
  const ObjectHandle apple = w.FindById("Apple|0|1.0|1.2");
  EXPECT_FLOAT_EQ(room.facing.at(fridge), 180.0f) << "faces the room";

  RenderScene scene;
  BuildRenderScene(w, room, &scene);
  RenderedView front;
  ASSERT_TRUE(SharedRenderer().Render(scene, CameraOf(w), &front).ok());
  EXPECT_GT(Pixels(front, fridge), 5000);
  EXPECT_EQ(Pixels(front, apple), 0);
  EXPECT_FALSE(w.IsVisible(apple));

  // open the fridge by its own rendered mask
  const PixelMask fridge_mask = MaskOfObject(front.instances, fridge);
  absl::StatusOr<ActionResult> opened =
      ActWithMask(w, room, SharedRenderer(), ActionType::kOpenObject, fridge_mask, &front);
  ASSERT_TRUE(opened.ok());
  EXPECT_TRUE(opened->success) << opened->message;
  EXPECT_EQ(opened->target, fridge);

  BuildRenderScene(w, room, &scene);
  ASSERT_TRUE(SharedRenderer().Render(scene, CameraOf(w), &front).ok());
  EXPECT_GT(Pixels(front, apple), 30);
  EXPECT_TRUE(w.IsVisible(apple)) << w.WhyNotVisible(apple);

  // pick the apple up by its mask; it then shows in front of the camera
  const PixelMask apple_mask = MaskOfObject(front.instances, apple);
  absl::StatusOr<ActionResult> picked =
      ActWithMask(w, room, SharedRenderer(), ActionType::kPickupObject, apple_mask, &front);
  ASSERT_TRUE(picked.ok());
  EXPECT_TRUE(picked->success) << picked->message;
  EXPECT_EQ(w.held(), apple);
  BuildRenderScene(w, room, &scene);
  ASSERT_TRUE(SharedRenderer().Render(scene, CameraOf(w), &front).ok());
  EXPECT_GT(Pixels(front, apple), 500);
  const PixelMask held = MaskOfObject(front.instances, apple);
  int64_t sx = 0, sy = 0;
  for (int y = 0; y < held.height; ++y) {
    for (int x = 0; x < held.width; ++x) {
      if (held.bits[static_cast<size_t>(y) * held.width + x]) sx += x, sy += y;
    }
  }
  EXPECT_GT(sx / held.Count(), 180) << "right of the centre";
  EXPECT_GT(sy / held.Count(), 180) << "below the centre";
}

// one container ahead of the agent (cell (0, 0), facing +z) holding one thing
SceneSpec OneContainer(ObjectClass container, Vec3 at, Vec3 item_at, int horizon) {
  SceneSpec spec;
  spec.name = "test_container";
  for (int gx = -4; gx <= 4; ++gx) {
    for (int gz = -4; gz <= 2; ++gz) spec.reachable.push_back({gx, gz});
  }
  ObjectSpec c;
  c.cls = container;
  c.id = "Container";
  c.center = at;
  c.open = HasFlags(container, kOpenable);
  ObjectSpec apple;
  apple.cls = ObjectClass::kApple;
  apple.id = "Apple";
  apple.center = item_at;
  apple.parent_id = c.id;
  spec.objects = {c, apple};
  spec.agent.cell = {0, 0};
  spec.agent.yaw = 0;
  spec.agent.horizon = horizon;
  return spec;
}

const RenderInstance* Drawn(const RenderScene& scene, ObjectHandle h) {
  for (const RenderInstance& r : scene.instances) {
    if (r.handle == h) return &r;
  }
  return nullptr;
}

TEST(WorldScene, AnAppleInAGarbageCanShowsFromAbove) {
  // a 0.45 m bin 0.6 m ahead, the apple on its floor, the agent looking down
  const SceneSpec spec = OneContainer(ObjectClass::kGarbageCan, {0, 0.225, 0.6}, {0, 0.06, 0.6}, 60);
  auto world = World::Create(spec);
  ASSERT_TRUE(world.ok()) << world.status();
  const RoomGeometry room = BuildRoomGeometry(**world, spec.reachable);
  RenderScene scene;
  BuildRenderScene(**world, room, &scene);
  RenderedView front;
  ASSERT_TRUE(SharedRenderer().Render(scene, CameraOf(**world), &front).ok());
  EXPECT_GT(Pixels(front, (*world)->FindById("Container")), 500);
  EXPECT_GT(Pixels(front, (*world)->FindById("Apple")), 30) << "the bin is open at the top";
}

TEST(WorldScene, AContainerIsDrawnAroundWhatItHoldsWithItsDoorJustInFront) {
  // a microwave (0.5 x 0.3 x 0.4) 1.2 m ahead on a counter, its apple at the
  // back left corner, partly outside the class box, as ALFRED has them
  SceneSpec spec = OneContainer(ObjectClass::kMicrowave, {0, 1.05, 1.2}, {-0.23, 0.95, 1.32}, 15);
  ObjectSpec counter;
  counter.cls = ObjectClass::kCounterTop;
  counter.id = "CounterTop";
  counter.center = {0, 1.0, 1.2};
  counter.extents = {1.6, 0.06, 0.65};
  spec.objects.push_back(counter);
  auto world = World::Create(spec);
  ASSERT_TRUE(world.ok()) << world.status();
  const World& w = **world;
  const RoomGeometry room = BuildRoomGeometry(w, spec.reachable);
  const ObjectHandle mw = w.FindById("Container"), apple = w.FindById("Apple");
  ASSERT_FLOAT_EQ(room.facing.at(mw), 180.0f);
  RenderScene scene;
  BuildRenderScene(w, room, &scene);
  const RenderInstance* m = Drawn(scene, mw);
  ASSERT_NE(m, nullptr);
  // facing -z: world x is its width, world z its depth
  const float wall_x = 0.12f * m->extents[0], wall_z = 0.12f * m->extents[2];
  EXPECT_LE(m->center[0] - m->extents[0] / 2 + wall_x, -0.23f - 0.045f) << "grown to the left";
  EXPECT_GE(m->center[0] + m->extents[0] / 2, 0.25f) << "its right side stays";
  const float front = m->center[2] - m->extents[2] / 2;  // the door side faces the agent
  EXPECT_NEAR(front, 1.32f - 0.045f - wall_z, 0.02f) << "moved back to the apple";
  EXPECT_FLOAT_EQ(m->extents[1], 0.3f);
  // the apple rests inside: on or above the inner floor, under the roof
  EXPECT_GE(0.95f - 0.045f, m->center[1] - m->extents[1] / 2 + 0.13f * m->extents[1] - 1e-4f);
  // the counter is cut around the microwave that passes through its top
  for (const RenderInstance& r : scene.instances) {
    if (r.handle != w.FindById("CounterTop")) continue;
    const bool apart = r.center[0] + r.extents[0] / 2 <= m->center[0] - m->extents[0] / 2 + 1e-4f ||
                       r.center[0] - r.extents[0] / 2 >= m->center[0] + m->extents[0] / 2 - 1e-4f ||
                       r.center[2] + r.extents[2] / 2 <= m->center[2] - m->extents[2] / 2 + 1e-4f ||
                       r.center[2] - r.extents[2] / 2 >= m->center[2] + m->extents[2] / 2 - 1e-4f;
    EXPECT_TRUE(apart) << "a counter piece at " << r.center[0] << ", " << r.center[2];
  }
  RenderedView front_view;
  ASSERT_TRUE(SharedRenderer().Render(scene, CameraOf(w), &front_view).ok());
  EXPECT_GT(Pixels(front_view, apple), 30);
}

TEST(WorldScene, AFridgeThroughACounterEndsItAndABasinEndsAtItsRim) {
  // a counter along x 1 m ahead, a fridge standing through its right end, a
  // sink basin in its middle holding a fork 10 cm below the basin's id height
  SceneSpec spec = OneContainer(ObjectClass::kSinkBasin, {0, 0.95, 1.0}, {0, 0.88, 1.0}, 45);
  spec.objects[1].cls = ObjectClass::kFork;
  spec.objects[1].id = "Fork";
  ObjectSpec counter;
  counter.cls = ObjectClass::kCounterTop;
  counter.id = "CounterTop";
  counter.center = {0, 0.9, 1.0};
  counter.extents = {2.4, 0.06, 0.65};
  ObjectSpec fridge;
  fridge.cls = ObjectClass::kFridge;
  fridge.id = "Fridge";
  fridge.center = {1.1, 0.9, 1.0};
  spec.objects.push_back(counter);
  spec.objects.push_back(fridge);
  auto world = World::Create(spec);
  ASSERT_TRUE(world.ok()) << world.status();
  const World& w = **world;
  const RoomGeometry room = BuildRoomGeometry(w, spec.reachable);
  RenderScene scene;
  BuildRenderScene(w, room, &scene);
  const RenderInstance* basin = Drawn(scene, w.FindById("Container"));
  ASSERT_NE(basin, nullptr);
  EXPECT_NEAR(basin->center[1] + basin->extents[1] / 2, 0.95f, 1e-4f) << "the rim at the id";
  EXPECT_LE(basin->center[1] - basin->extents[1] / 2 + 0.13f * basin->extents[1], 0.88f - 0.01f + 1e-4f)
      << "the floor under the fork";
  const RenderInstance* f = Drawn(scene, w.FindById("Fridge"));
  ASSERT_NE(f, nullptr);
  const bool quarter = std::fmod(f->yaw_deg, 180.0f) != 0.0f;
  const float fridge_x0 = f->center[0] - (quarter ? f->extents[2] : f->extents[0]) / 2;
  int pieces = 0;
  for (const RenderInstance& r : scene.instances) {
    if (r.handle != w.FindById("CounterTop")) continue;
    ++pieces;
    EXPECT_LE(r.center[0] + r.extents[0] / 2, fridge_x0 + 1e-4f)
        << "no counter beside the fridge, at " << r.center[0] << ", " << r.center[2];
  }
  EXPECT_GE(pieces, 3) << "left of the basin, in front of and behind it";
}

// A room with a fridge 2 m ahead of the agent; `hole` leaves the cells
// between them (0.25-0.75 m ahead, 0.75 m wide) out of the reachable grid.
SceneSpec FridgeAcrossTheRoom(bool hole) {
  SceneSpec spec;
  spec.name = "test_hole";
  for (int gx = -4; gx <= 4; ++gx) {
    for (int gz = -4; gz <= 5; ++gz) {
      if (hole && gx >= -1 && gx <= 1 && gz >= 1 && gz <= 3) continue;
      spec.reachable.push_back({gx, gz});
    }
  }
  ObjectSpec fridge;
  fridge.cls = ObjectClass::kFridge;
  fridge.id = "Fridge";
  fridge.center = {0, 0.9, 2.0};
  spec.objects = {fridge};
  spec.agent.cell = {0, 0};
  spec.agent.yaw = 0;
  spec.agent.horizon = 0;
  return spec;
}

bool Covers(const RenderInstance& r, double x, double z) {
  return std::fabs(x - r.center[0]) < r.extents[0] / 2 && std::fabs(z - r.center[2]) < r.extents[2] / 2;
}

// The wall columns (shell pieces past the six of the room's box) over the
// hole's cells, one per row of the hole.
std::vector<RenderInstance> ColumnsOverTheHole(const RoomGeometry& room) {
  std::vector<RenderInstance> out;
  for (auto it = room.shell.begin() + 6; it != room.shell.end(); ++it) {
    for (int gz = 1; gz <= 3; ++gz) {
      if (Covers(*it, 0, gz * kGridSize)) out.push_back(*it);
    }
  }
  return out;
}

TEST(WorldScene, ABlockedCellNoObjectExplainsIsAWallInView) {
  for (bool hole : {false, true}) {
    const SceneSpec spec = FridgeAcrossTheRoom(hole);
    auto world = World::Create(spec);
    ASSERT_TRUE(world.ok()) << world.status();
    const RoomGeometry room = BuildRoomGeometry(**world, spec.reachable);
    const std::vector<RenderInstance> columns = ColumnsOverTheHole(room);
    for (const GridCell& c : spec.reachable) {
      for (auto r = room.shell.begin() + 6; r != room.shell.end(); ++r) {
        EXPECT_FALSE(Covers(*r, c.gx * kGridSize, c.gz * kGridSize)) << "a wall on a reachable cell";
      }
    }
    RenderScene scene;
    BuildRenderScene(**world, room, &scene);
    RenderedView front;
    ASSERT_TRUE(SharedRenderer().Render(scene, CameraOf(**world), &front).ok());
    const int64_t fridge = Pixels(front, (*world)->FindById("Fridge"));
    if (!hole) {
      EXPECT_TRUE(columns.empty());
      EXPECT_GT(fridge, 2000);
      continue;
    }
    // one column per row of the hole, each 3 cells long, floor to ceiling
    ASSERT_EQ(columns.size(), 3u);
    for (int gz = 1; gz <= 3; ++gz) {
      const RenderInstance& r = columns[gz - 1];
      EXPECT_EQ(r.class_name, "Wall");
      EXPECT_TRUE(Covers(r, 0, gz * kGridSize) && Covers(r, -0.25, gz * kGridSize) &&
                  Covers(r, 0.25, gz * kGridSize));
      EXPECT_FLOAT_EQ(r.extents[0], 0.75f);
      const RenderInstance &floor = room.shell[0], &ceiling = room.shell[1];
      EXPECT_NEAR(r.center[1] - r.extents[1] / 2, floor.center[1] + floor.extents[1] / 2, 1e-4f);
      EXPECT_NEAR(r.center[1] + r.extents[1] / 2, ceiling.center[1] - ceiling.extents[1] / 2, 1e-4f);
    }
    EXPECT_EQ(fridge, 0) << "the wall ahead hides the fridge";
    EXPECT_FALSE((*world)->Act({ActionType::kMoveAhead}).success) << "and it is what blocks";
  }
}

TEST(WorldScene, ABlockedCellNextToAnObjectStaysOpenFloor) {
  // the same hole, with an ottoman standing at its far side: the ottoman
  // explains the blocked cells, so they are drawn as floor with the ottoman on it
  SceneSpec spec = FridgeAcrossTheRoom(true);
  spec.agent.horizon = 30;
  ObjectSpec ottoman;
  ottoman.cls = ObjectClass::kOttoman;
  ottoman.id = "Ottoman";
  ottoman.center = {0, 0.2, 0.75};
  spec.objects.push_back(ottoman);
  auto world = World::Create(spec);
  ASSERT_TRUE(world.ok()) << world.status();
  const RoomGeometry room = BuildRoomGeometry(**world, spec.reachable);
  EXPECT_TRUE(ColumnsOverTheHole(room).empty());
  RenderScene scene;
  BuildRenderScene(**world, room, &scene);
  RenderedView front;
  ASSERT_TRUE(SharedRenderer().Render(scene, CameraOf(**world), &front).ok());
  EXPECT_GT(Pixels(front, (*world)->FindById("Ottoman")), 1000);
  EXPECT_GT(Pixels(front, (*world)->FindById("Fridge")), 500) << "seen over the ottoman";
}

TEST(WorldScene, PanoramaSeesTheSidesWithoutChangingTheWorld) {
  auto world = World::Create(Kitchen());
  ASSERT_TRUE(world.ok());
  World& w = **world;
  const RoomGeometry room = BuildRoomGeometry(w, Kitchen().reachable);
  const uint64_t before = w.Hash();
  RenderScene scene;
  BuildRenderScene(w, room, &scene);
  Perception perception;
  Panorama pano;
  ASSERT_TRUE(RenderPanorama(SharedRenderer(), perception, scene, CameraOf(w), &pano).ok());
  EXPECT_EQ(w.Hash(), before);
  const ObjectHandle counter = w.FindById("CounterTop|1.6|0.9|0");
  const ObjectHandle fridge = w.FindById("Fridge|0|0.9|1.2");
  auto has = [](const PanoramaView& v, ObjectHandle h) {
    for (const Detection& d : v.detections) {
      if (d.label_handle == h) return true;
    }
    return false;
  };
  EXPECT_TRUE(has(pano.views[0], fridge));
  EXPECT_FALSE(has(pano.views[2], fridge)) << "behind";
  EXPECT_TRUE(has(pano.views[1], counter)) << "to the right";
  for (const PanoramaView& v : pano.views) {
    EXPECT_LE(v.detections.size(), static_cast<size_t>(kMaxFrontDetections));
    for (const Detection& d : v.detections) EXPECT_FALSE(d.label_class.empty());
  }
  EXPECT_FLOAT_EQ(pano.views[1].camera.yaw_deg, 90.0f);
  EXPECT_FLOAT_EQ(pano.views[3].camera.horizon_deg, 15.0f);
}

}  // namespace
}  // namespace embert::sim::render
