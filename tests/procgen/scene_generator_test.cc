// Procedural layouts and scenes: valid, reachable, deterministic, per-kind classes.
#include "embert/sim/procgen/scene_generator.h"

#include <algorithm>
#include <set>
#include <string>

#include "embert/sim/world.h"
#include "gtest/gtest.h"

namespace embert::sim::procgen {
namespace {

using C = ObjectClass;

bool HasClass(const SceneSpec& s, ObjectClass c) {
  return std::any_of(s.objects.begin(), s.objects.end(), [c](const ObjectSpec& o) { return o.cls == c; });
}

const ObjectSpec* Find(const SceneSpec& s, const std::string& id) {
  for (const ObjectSpec& o : s.objects) {
    if (o.id == id) return &o;
  }
  return nullptr;
}

TEST(SceneGenerator, LayoutsAreValidWorldsWithTheirKindsFurniture) {
  for (int k = 0; k < kNumRoomKinds; ++k) {
    const RoomKind kind = static_cast<RoomKind>(k);
    for (int i : {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 60, 119, 120, 135, 149}) {
      auto spec = GenerateLayout({kind, i});
      ASSERT_TRUE(spec.ok()) << spec.status();
      ASSERT_TRUE(spec->Validate().ok()) << spec->Validate();
      ASSERT_TRUE(World::Create(*spec).ok());
      EXPECT_GE(spec->reachable.size(), 30u);
      if (kind == RoomKind::kKitchen) {
        for (C c : {C::kFridge, C::kMicrowave, C::kSinkBasin, C::kFaucet, C::kStoveBurner, C::kCounterTop}) {
          EXPECT_TRUE(HasClass(*spec, c)) << spec->name << " lacks " << ClassName(c);
        }
      }
      if (kind == RoomKind::kBathroom) {
        EXPECT_TRUE(HasClass(*spec, C::kToilet));
        EXPECT_TRUE(HasClass(*spec, C::kSinkBasin));
      }
      if (kind == RoomKind::kLivingRoom || kind == RoomKind::kBedroom) {
        EXPECT_TRUE(HasClass(*spec, C::kDeskLamp) || HasClass(*spec, C::kFloorLamp)) << spec->name;
      }
      if (kind == RoomKind::kBedroom) {
        EXPECT_TRUE(HasClass(*spec, C::kBed));
      }
      if (kind == RoomKind::kLivingRoom) {
        EXPECT_TRUE(HasClass(*spec, C::kSofa));
      }
    }
  }
}

TEST(SceneGenerator, NoReachableCellLiesUnderFloorFurniture) {
  for (int k = 0; k < kNumRoomKinds; ++k) {
    for (int i = 0; i < 12; ++i) {
      auto spec = GenerateLayout({static_cast<RoomKind>(k), i});
      ASSERT_TRUE(spec.ok());
      for (const ObjectSpec& o : spec->objects) {
        if (o.center.y - o.extents.y / 2 > 1.0) continue;  // wall cabinets hang above the floor
        for (const GridCell& c : spec->reachable) {
          const double x = c.gx * kGridSize, z = c.gz * kGridSize;
          const bool under =
              std::abs(x - o.center.x) < o.extents.x / 2 && std::abs(z - o.center.z) < o.extents.z / 2;
          EXPECT_FALSE(under) << spec->name << ": cell (" << c.gx << ", " << c.gz << ") under " << o.id;
        }
      }
    }
  }
}

TEST(SceneGenerator, LayoutIsFixedAndContentsFollowTheSeed) {
  const LayoutId id{RoomKind::kKitchen, 11};
  auto a = GenerateScene({id, 5, {}, {}, {}});
  auto b = GenerateScene({id, 5, {}, {}, {}});
  auto c = GenerateScene({id, 6, {}, {}, {}});
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  ASSERT_EQ(a->objects.size(), b->objects.size());
  for (size_t i = 0; i < a->objects.size(); ++i) {
    EXPECT_EQ(a->objects[i].id, b->objects[i].id);
    EXPECT_EQ(a->objects[i].center.x, b->objects[i].center.x);
  }
  EXPECT_EQ(a->reachable.size(), c->reachable.size());
  // same furniture, different objects
  std::set<std::string> fa, fc, pa, pc;
  for (const ObjectSpec& o : a->objects) (HasFlags(o.cls, kPickupable) ? pa : fa).insert(o.id);
  for (const ObjectSpec& o : c->objects) (HasFlags(o.cls, kPickupable) ? pc : fc).insert(o.id);
  EXPECT_EQ(fa, fc);
  EXPECT_NE(pa, pc);
}

TEST(SceneGenerator, ObjectsComeFromTheKindsListsAndSitInReceptaclesThatTakeThem) {
  for (int k = 0; k < kNumRoomKinds; ++k) {
    const RoomKind kind = static_cast<RoomKind>(k);
    const auto& pool = PickupableClasses(kind);
    for (uint64_t seed = 0; seed < 10; ++seed) {
      auto spec = GenerateScene({{kind, static_cast<int>(seed)}, seed, {}, {}, {}});
      ASSERT_TRUE(spec.ok()) << spec.status();
      ASSERT_TRUE(World::Create(*spec).ok());
      int pickupables = 0;
      for (const ObjectSpec& o : spec->objects) {
        if (!HasFlags(o.cls, kPickupable)) continue;
        ++pickupables;
        EXPECT_NE(std::find(pool.begin(), pool.end(), o.cls), pool.end()) << ClassName(o.cls);
        const ObjectSpec* p = Find(*spec, o.parent_id);
        ASSERT_NE(p, nullptr) << o.id;
        EXPECT_TRUE(CanContain(p->cls, o.cls)) << ClassName(p->cls) << " " << ClassName(o.cls);
        // resting on the top, or on the floor of the inside for openables
        const double rest = HasFlags(p->cls, kOpenable) ? p->center.y - p->extents.y / 2 + 0.01
                                                        : p->center.y + p->extents.y / 2;
        EXPECT_NEAR(o.center.y - o.extents.y / 2, rest, 0.002) << o.id;
      }
      EXPECT_GE(pickupables, 5) << spec->name;
    }
  }
}

TEST(SceneGenerator, RequiredObjectsAvoidTheGivenReceptacles) {
  SceneRequest r{
      {RoomKind::kKitchen, 3}, 9, {C::kApple, C::kApple, C::kMug}, {C::kCounterTop, C::kFridge}, {C::kApple}};
  auto spec = GenerateScene(r);
  ASSERT_TRUE(spec.ok()) << spec.status();
  int apples = 0;
  for (const ObjectSpec& o : spec->objects) {
    if (o.cls != C::kApple && o.cls != C::kMug) continue;
    const ObjectSpec* p = Find(*spec, o.parent_id);
    ASSERT_NE(p, nullptr);
    if (o.cls == C::kApple) {
      ++apples;
      if (apples <= 2) {
        EXPECT_NE(p->cls, C::kCounterTop);
        EXPECT_NE(p->cls, C::kFridge);
        EXPECT_TRUE(o.dirty);
      }
    }
  }
  EXPECT_GE(apples, 2);
  // a class nothing in the layout takes
  SceneRequest bad{
      {RoomKind::kBathroom, 3}, 9, {C::kBasketBall}, {C::kCounterTop, C::kShelf, C::kCabinet}, {}};
  auto none = GenerateScene(bad);
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_FALSE(GenerateLayout({RoomKind::kKitchen, kTrainLayouts + kHeldOutLayouts}).ok());
}

}  // namespace
}  // namespace embert::sim::procgen
