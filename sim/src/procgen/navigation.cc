// Visibility at hypothetical poses and A* to a viewing pose.
#include "embert/sim/procgen/navigation.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <queue>
#include <tuple>

#include "absl/strings/str_cat.h"
#include "embert/sim/world.h"

namespace embert::sim::procgen {
namespace {

constexpr int kDx[4] = {0, 1, 0, -1};
constexpr int kDz[4] = {1, 0, -1, 0};
constexpr int kNumHorizons = (kHorizonMax - kHorizonMin) / kHorizonStep + 1;

}  // namespace

Navigator::Navigator(const World& world, const std::vector<GridCell>& reachable) : world_(world) {
  int x1 = INT_MIN, z1 = INT_MIN;
  x0_ = INT_MAX;
  z0_ = INT_MAX;
  for (const GridCell& c : reachable) {
    x0_ = std::min(x0_, c.gx);
    z0_ = std::min(z0_, c.gz);
    x1 = std::max(x1, c.gx);
    z1 = std::max(z1, c.gz);
  }
  if (reachable.empty()) return;
  w_ = x1 - x0_ + 1;
  d_ = z1 - z0_ + 1;
  free_.assign(static_cast<size_t>(w_ * d_), 0);
  for (const GridCell& c : reachable) {
    free_[static_cast<size_t>((c.gz - z0_) * w_ + (c.gx - x0_))] = world.IsFree(c) ? 1 : 0;
  }
}

Navigator::~Navigator() = default;

int Navigator::CellIndex(GridCell c) const { return (c.gz - z0_) * w_ + (c.gx - x0_); }

bool Navigator::IsFreeCell(GridCell c) const {
  const int x = c.gx - x0_, z = c.gz - z0_;
  return x >= 0 && z >= 0 && x < w_ && z < d_ && free_[static_cast<size_t>(z * w_ + x)];
}

bool Navigator::SeesFromCell(GridCell cell, ObjectHandle h, bool ignore_enclosure) const {
  const World::SightQuery query{.check_view = false, .ignore_enclosure = ignore_enclosure};
  return world_.SightFrom(AgentPose{.cell = cell}, h, query).kind == World::Sight::kVisible;
}

bool Navigator::InFrustum(const AgentPose& pose, ObjectHandle h) const {
  return world_.InFieldOfView(pose, h);
}

bool Navigator::VisibleFrom(const AgentPose& pose, ObjectHandle h, bool ignore_enclosure) const {
  return SeesFromCell(pose.cell, h, ignore_enclosure) && InFrustum(pose, h);
}

AgentPose Navigator::Apply(const AgentPose& from, const std::vector<ActionType>& actions) {
  AgentPose p = from;
  for (ActionType a : actions) {
    switch (a) {
      case ActionType::kMoveAhead:
        p.cell = {p.cell.gx + kDx[p.yaw / 90], p.cell.gz + kDz[p.yaw / 90]};
        break;
      case ActionType::kRotateLeft:
        p.yaw = (p.yaw + 270) % 360;
        break;
      case ActionType::kRotateRight:
        p.yaw = (p.yaw + 90) % 360;
        break;
      case ActionType::kLookUp:
        p.horizon -= kHorizonStep;
        break;
      case ActionType::kLookDown:
        p.horizon += kHorizonStep;
        break;
      default:
        break;
    }
  }
  return p;
}

absl::StatusOr<std::vector<ActionType>> Navigator::Search(const AgentPose& from, const std::vector<int>& goal,
                                                          const std::vector<GridCell>& goal_cells,
                                                          int* last) const {
  const int n = w_ * d_;
  // admissible heuristic: Manhattan distance to the nearest goal cell
  std::vector<int> heur(static_cast<size_t>(n), INT_MAX);
  for (int i = 0; i < n; ++i) {
    const int x = i % w_ + x0_, z = i / w_ + z0_;
    for (const GridCell& g : goal_cells) {
      heur[static_cast<size_t>(i)] =
          std::min(heur[static_cast<size_t>(i)], std::abs(g.gx - x) + std::abs(g.gz - z));
    }
  }
  // A* over states s = 4 * cell + yaw/90, plus one virtual terminal state 4n
  const int terminal = 4 * n;
  std::vector<int> dist(static_cast<size_t>(terminal + 1), INT_MAX),
      prev(static_cast<size_t>(terminal + 1), -1);
  std::vector<ActionType> via(static_cast<size_t>(terminal + 1), ActionType::kStop);
  using Entry = std::tuple<int, int, int>;  // f, g, state: ties break by state id
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> open;
  const int s0 = 4 * CellIndex(from.cell) + from.yaw / 90;
  dist[static_cast<size_t>(s0)] = 0;
  open.push({heur[static_cast<size_t>(s0 / 4)], 0, s0});
  while (!open.empty()) {
    // plain names, not structured bindings: clang 14 (the fuzz build) cannot capture those
    const int g = std::get<1>(open.top()), s = std::get<2>(open.top());
    open.pop();
    if (g != dist[static_cast<size_t>(s)]) continue;
    if (s == terminal) break;
    const int cell = s / 4, k = s % 4;
    const GridCell c{cell % w_ + x0_, cell / w_ + z0_};
    auto relax = [&](int t, int cost, ActionType a, int h) {
      if (g + cost < dist[static_cast<size_t>(t)]) {
        dist[static_cast<size_t>(t)] = g + cost;
        prev[static_cast<size_t>(t)] = s;
        via[static_cast<size_t>(t)] = a;
        open.push({g + cost + h, g + cost, t});
      }
    };
    const int gcost = goal[static_cast<size_t>(s)];
    if (gcost >= 0) relax(terminal, gcost, ActionType::kStop, 0);
    const GridCell next{c.gx + kDx[k], c.gz + kDz[k]};
    if (IsFreeCell(next)) {
      const int t = 4 * CellIndex(next) + k;
      relax(t, 1, ActionType::kMoveAhead, heur[static_cast<size_t>(t / 4)]);
    }
    relax(4 * cell + (k + 3) % 4, 1, ActionType::kRotateLeft, heur[static_cast<size_t>(cell)]);
    relax(4 * cell + (k + 1) % 4, 1, ActionType::kRotateRight, heur[static_cast<size_t>(cell)]);
  }
  if (dist[static_cast<size_t>(terminal)] == INT_MAX) return absl::NotFoundError("no path");
  std::vector<ActionType> path;
  *last = prev[static_cast<size_t>(terminal)];
  for (int s = *last; s != s0; s = prev[static_cast<size_t>(s)]) path.push_back(via[static_cast<size_t>(s)]);
  std::reverse(path.begin(), path.end());
  return path;
}

absl::StatusOr<std::vector<ActionType>> Navigator::PathToView(const AgentPose& from,
                                                              const std::vector<ObjectHandle>& targets,
                                                              bool ignore_enclosure,
                                                              const std::vector<AgentPose>& exclude) const {
  const int n = w_ * d_;
  // goal[(cell, yaw)] = the horizon change to the nearest seeing horizon (-1: none)
  std::vector<int> goal(static_cast<size_t>(4 * n), -1);
  std::vector<GridCell> goal_cells;
  for (int z = 0; z < d_; ++z) {
    for (int x = 0; x < w_; ++x) {
      const GridCell c{x + x0_, z + z0_};
      if (!free_[static_cast<size_t>(z * w_ + x)]) continue;
      bool sees = true;
      for (ObjectHandle t : targets) sees = sees && SeesFromCell(c, t, ignore_enclosure);
      if (!sees) continue;
      bool any = false;
      for (int k = 0; k < 4; ++k) {
        int best = -1;
        for (int hi = 0; hi < kNumHorizons; ++hi) {
          const AgentPose p{c, 90 * k, kHorizonMin + hi * kHorizonStep};
          bool all = true;
          for (ObjectHandle t : targets) all = all && InFrustum(p, t);
          if (!all) continue;
          bool excluded = false;
          for (const AgentPose& e : exclude) excluded |= e == p;
          if (excluded) continue;
          const int cost = std::abs(p.horizon - from.horizon) / kHorizonStep;
          if (best < 0 || cost < best) best = cost;
        }
        goal[static_cast<size_t>(4 * CellIndex(c) + k)] = best;
        any |= best >= 0;
      }
      if (any) goal_cells.push_back(c);
    }
  }
  if (goal_cells.empty() || !IsFreeCell(from.cell)) {
    return absl::NotFoundError(absl::StrCat("no reachable pose sees the ", targets.size(), " target(s)"));
  }
  int last = -1;
  absl::StatusOr<std::vector<ActionType>> found = Search(from, goal, goal_cells, &last);
  if (!found.ok()) return absl::NotFoundError("no path to a pose that sees the target(s)");
  std::vector<ActionType> path = *std::move(found);
  // then the horizon: the nearest one from which every target is in view
  const GridCell c{(last / 4) % w_ + x0_, (last / 4) / w_ + z0_};
  const int yaw = 90 * (last % 4);
  int best_h = from.horizon;
  int best_cost = INT_MAX;
  for (int hi = 0; hi < kNumHorizons; ++hi) {
    const AgentPose p{c, yaw, kHorizonMin + hi * kHorizonStep};
    bool all = true;
    for (ObjectHandle t : targets) all = all && InFrustum(p, t);
    bool excluded = false;
    for (const AgentPose& e : exclude) excluded |= e == p;
    const int cost = std::abs(p.horizon - from.horizon);
    if (all && !excluded && cost < best_cost) best_cost = cost, best_h = p.horizon;
  }
  for (int h = from.horizon; h != best_h; h += (best_h > h ? kHorizonStep : -kHorizonStep)) {
    path.push_back(best_h > h ? ActionType::kLookDown : ActionType::kLookUp);
  }
  return path;
}

absl::StatusOr<std::vector<ActionType>> Navigator::PathToPose(const AgentPose& from,
                                                              const AgentPose& to) const {
  if (!IsFreeCell(from.cell) || !IsFreeCell(to.cell) || from.yaw % 90 != 0 || to.yaw % 90 != 0) {
    return absl::NotFoundError(absl::StrCat("pose (", to.cell.gx, ", ", to.cell.gz, ", yaw ", to.yaw,
                                            ") is not a free cell at a right-angle heading"));
  }
  std::vector<int> goal(static_cast<size_t>(4 * w_ * d_), -1);
  goal[static_cast<size_t>(4 * CellIndex(to.cell) + to.yaw / 90)] = 0;
  int last = -1;
  absl::StatusOr<std::vector<ActionType>> path = Search(from, goal, {to.cell}, &last);
  if (!path.ok()) {
    return absl::NotFoundError(absl::StrCat("no path from (", from.cell.gx, ", ", from.cell.gz, ") to (",
                                            to.cell.gx, ", ", to.cell.gz, ")"));
  }
  for (int h = from.horizon; h != to.horizon; h += (to.horizon > h ? kHorizonStep : -kHorizonStep)) {
    path->push_back(to.horizon > h ? ActionType::kLookDown : ActionType::kLookUp);
  }
  return path;
}

}  // namespace embert::sim::procgen
