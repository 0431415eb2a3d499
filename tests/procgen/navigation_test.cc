// Navigator: the visibility mirror agrees with the World, and A* is optimal.
#include "embert/sim/procgen/navigation.h"

#include <deque>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "embert/sim/procgen/scene_generator.h"
#include "embert/sim/world.h"
#include "gtest/gtest.h"

namespace embert::sim::procgen {
namespace {

std::unique_ptr<World> Build(const SceneSpec& s) {
  auto w = World::Create(s);
  EXPECT_TRUE(w.ok()) << w.status();
  return std::move(*w);
}

TEST(Navigator, VisibleFromAgreesWithTheWorldAlongARandomWalk) {
  int checked = 0, visible = 0, agree = 0;
  std::vector<std::string> disagreements;
  for (int k = 0; k < kNumRoomKinds; ++k) {
    auto spec = GenerateScene({{static_cast<RoomKind>(k), 4 + k}, 77, {}, {}, {}});
    ASSERT_TRUE(spec.ok());
    auto world = Build(*spec);
    Navigator nav(*world, spec->reachable);
    uint64_t x = 12345 + k;
    for (int step = 0; step < 150; ++step) {
      x = x * 6364136223846793005ull + 1442695040888963407ull;
      static constexpr ActionType kMoves[] = {ActionType::kMoveAhead,  ActionType::kMoveAhead,
                                              ActionType::kRotateLeft, ActionType::kRotateRight,
                                              ActionType::kLookUp,     ActionType::kLookDown};
      Action a;
      a.type = kMoves[(x >> 33) % 6];
      world->Act(a);
      for (const Object& o : world->objects()) {
        const bool want = world->IsVisible(o.handle);
        const bool got = nav.VisibleFrom(world->agent(), o.handle, false);
        if (got != want && disagreements.size() < 5) {
          disagreements.push_back(o.id + " " + world->WhyNotVisible(o.handle));
        }
        agree += got == want;
        ++checked;
        visible += want;
      }
    }
  }
  // the mirror only proposes poses (the World decides), but it must rarely be wrong
  EXPECT_GE(agree, 0.99 * checked) << agree << " of " << checked << "; e.g. "
                                   << (disagreements.empty() ? "" : disagreements[0]);
  EXPECT_GT(visible, 50);
  EXPECT_GT(checked, 5000);
}

TEST(Navigator, PathToViewIsShortestAndEndsSeeingTheTarget) {
  auto spec = GenerateScene({{RoomKind::kKitchen, 21}, 3, {}, {}, {}});
  ASSERT_TRUE(spec.ok());
  auto world = Build(*spec);
  Navigator nav(*world, spec->reachable);
  int tested = 0;
  for (const Object& target : world->objects()) {
    if (world->IsEnclosed(target.handle)) continue;
    const AgentPose from = world->agent();
    auto path = nav.PathToView(from, {target.handle}, false, {});
    if (!path.ok()) continue;
    // brute force: BFS over (cell, yaw), horizons costed separately
    std::map<std::tuple<int, int, int>, int> dist;
    std::deque<AgentPose> q{from};
    dist[{from.cell.gx, from.cell.gz, from.yaw}] = 0;
    int best = 1 << 30;
    while (!q.empty()) {
      const AgentPose p = q.front();
      q.pop_front();
      const int d = dist[{p.cell.gx, p.cell.gz, p.yaw}];
      for (int h = kHorizonMin; h <= kHorizonMax; h += kHorizonStep) {
        AgentPose v = p;
        v.horizon = h;
        if (nav.VisibleFrom(v, target.handle, false))
          best = std::min(best, d + std::abs(h - from.horizon) / kHorizonStep);
      }
      for (ActionType a : {ActionType::kMoveAhead, ActionType::kRotateLeft, ActionType::kRotateRight}) {
        const AgentPose n = Navigator::Apply(p, {a});
        if (a == ActionType::kMoveAhead && !world->IsFree(n.cell)) continue;
        bool reachable = false;
        for (const GridCell& c : spec->reachable) reachable |= c == n.cell;
        if (!reachable) continue;
        if (dist.emplace(std::make_tuple(n.cell.gx, n.cell.gz, n.yaw), d + 1).second) q.push_back(n);
      }
    }
    EXPECT_EQ(static_cast<int>(path->size()), best) << target.id;
    const AgentPose end = Navigator::Apply(from, *path);
    EXPECT_TRUE(nav.VisibleFrom(end, target.handle, false)) << target.id;
    ++tested;
  }
  EXPECT_GE(tested, 10);
}

TEST(Navigator, PathToPoseIsShortestAndArrivesExactly) {
  auto spec = GenerateScene({{RoomKind::kLivingRoom, 5}, 11, {}, {}, {}});
  ASSERT_TRUE(spec.ok());
  auto world = Build(*spec);
  Navigator nav(*world, spec->reachable);
  std::vector<GridCell> free;
  for (const GridCell& c : spec->reachable) {
    if (world->IsFree(c)) free.push_back(c);
  }
  ASSERT_GE(free.size(), 10u);
  const AgentPose from = world->agent();
  // brute force: BFS over (cell, yaw) from the agent's pose
  std::map<std::tuple<int, int, int>, int> dist;
  std::deque<AgentPose> q{from};
  dist[{from.cell.gx, from.cell.gz, from.yaw}] = 0;
  while (!q.empty()) {
    const AgentPose p = q.front();
    q.pop_front();
    const int d = dist[{p.cell.gx, p.cell.gz, p.yaw}];
    for (ActionType a : {ActionType::kMoveAhead, ActionType::kRotateLeft, ActionType::kRotateRight}) {
      const AgentPose n = Navigator::Apply(p, {a});
      bool ok = false;
      for (const GridCell& c : free) ok |= c == n.cell;
      if (ok && dist.emplace(std::make_tuple(n.cell.gx, n.cell.gz, n.yaw), d + 1).second) q.push_back(n);
    }
  }
  int tested = 0;
  for (size_t i = 0; i < free.size(); i += 3) {
    const AgentPose to{free[i], static_cast<int>(90 * (i % 4)),
                       kHorizonMin + kHorizonStep * static_cast<int>(i % 5)};
    auto path = nav.PathToPose(from, to);
    auto it = dist.find({to.cell.gx, to.cell.gz, to.yaw});
    if (it == dist.end()) {
      EXPECT_FALSE(path.ok()) << "(" << to.cell.gx << ", " << to.cell.gz << ") is not reachable";
      continue;
    }
    ASSERT_TRUE(path.ok()) << path.status();
    EXPECT_EQ(static_cast<int>(path->size()),
              it->second + std::abs(to.horizon - from.horizon) / kHorizonStep);
    const AgentPose end = Navigator::Apply(from, *path);
    EXPECT_TRUE(end == to);
    ++tested;
  }
  EXPECT_GE(tested, 3);
  auto here = nav.PathToPose(from, from);
  ASSERT_TRUE(here.ok());
  EXPECT_TRUE(here->empty());
  EXPECT_FALSE(nav.PathToPose(from, AgentPose{{from.cell.gx + 1000, from.cell.gz}, 0, 30}).ok());
}

TEST(Navigator, ExcludedPosesAreAvoidedAndUnseeableTargetsFail) {
  auto spec = GenerateScene({{RoomKind::kBedroom, 2}, 8, {}, {}, {}});
  ASSERT_TRUE(spec.ok());
  auto world = Build(*spec);
  Navigator nav(*world, spec->reachable);
  ObjectHandle target = kNoObject;
  for (const Object& o : world->objects()) {
    if (o.Is(kPickupable) && !world->IsEnclosed(o.handle)) target = o.handle;
  }
  ASSERT_NE(target, kNoObject);
  auto first = nav.PathToView(world->agent(), {target}, false, {});
  ASSERT_TRUE(first.ok());
  const AgentPose end = Navigator::Apply(world->agent(), *first);
  auto second = nav.PathToView(world->agent(), {target}, false, {end});
  ASSERT_TRUE(second.ok());
  const AgentPose end2 = Navigator::Apply(world->agent(), *second);
  EXPECT_FALSE(end2 == end);
  EXPECT_FALSE(nav.PathToView(world->agent(), {kNoObject}, false, {}).ok());
}

}  // namespace
}  // namespace embert::sim::procgen
