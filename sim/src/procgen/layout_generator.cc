// Room footprints and furniture of procedural layouts.
#include <algorithm>
#include <cstdio>
#include <deque>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "embert/sim/procgen/scene_generator.h"
#include "geometry.h"

namespace embert::sim::procgen {
namespace {

// what a unit carries on or around it
enum class Extra { kNone, kSink, kStove, kMicrowave, kCoffeeMachine, kToaster, kTelevision, kDeskLamp };

struct UnitDef {
  ObjectClass cls;
  int w_min, w_max, depth;                     // cells along the wall, cells from the wall
  double y_lo, y_hi;                           // vertical extent of the box
  int n_min, n_max;                            // how many of this unit a layout has
  bool middle = false;                         // stands free in the room instead of against a wall
  std::vector<Extra> extras = {Extra::kNone};  // one is drawn per unit
  double upper_cabinets = 0.0;                 // chance of wall cabinets above it
};

using C = ObjectClass;

const std::vector<UnitDef>& UnitsOf(RoomKind kind) {
  static const PerRoomKind<std::vector<UnitDef>> kUnits = {{
      // kitchen
      {
          {C::kFridge, 3, 3, 3, 0.0, 1.8, 1, 1},
          {C::kSink, 3, 4, 3, 0.0, 0.75, 1, 1, false, {Extra::kSink}},
          {C::kCounterTop, 3, 3, 3, 0.0, 0.9, 1, 1, false, {Extra::kStove}},
          {C::kCounterTop, 4, 6, 3, 0.0, 0.92, 1, 1, false, {Extra::kMicrowave}, 0.6},
          {C::kCounterTop,
           4,
           7,
           3,
           0.0,
           0.92,
           1,
           2,
           false,
           {Extra::kNone, Extra::kCoffeeMachine, Extra::kToaster},
           0.6},
          {C::kGarbageCan, 2, 2, 2, 0.0, 0.45, 0, 1},
          {C::kDrawer, 2, 2, 2, 0.0, 0.75, 0, 1},
          {C::kSideTable, 2, 3, 2, 0.0, 0.7, 0, 1},
          {C::kDiningTable, 6, 7, 4, 0.0, 0.75, 0, 1, true},
          {C::kCounterTop, 5, 6, 3, 0.0, 0.92, 0, 1, true},
      },
      // living room
      {
          {C::kSofa, 8, 9, 4, 0.0, 0.55, 1, 1},
          {C::kTVStand, 6, 7, 2, 0.0, 0.55, 1, 1, false, {Extra::kTelevision}},
          {C::kSideTable, 2, 3, 2, 0.0, 0.65, 1, 2, false, {Extra::kDeskLamp, Extra::kNone}},
          {C::kArmChair, 4, 4, 4, 0.0, 0.55, 0, 2},
          {C::kFloorLamp, 2, 2, 2, 0.0, 1.7, 0, 1},
          {C::kDresser, 5, 6, 2, 0.0, 0.9, 0, 1, false, {Extra::kNone, Extra::kDeskLamp}},
          {C::kShelf, 3, 4, 2, 0.0, 0.9, 0, 1},
          {C::kDrawer, 2, 2, 2, 0.0, 0.75, 0, 1},
          {C::kGarbageCan, 2, 2, 2, 0.0, 0.45, 0, 1},
          {C::kCabinet, 3, 3, 2, 0.0, 0.9, 0, 1},
          {C::kCoffeeTable, 5, 5, 3, 0.0, 0.45, 1, 1, true},
          {C::kOttoman, 3, 3, 3, 0.0, 0.45, 0, 1, true},
      },
      // bedroom
      {
          {C::kBed, 7, 7, 9, 0.0, 0.6, 1, 1},
          {C::kSideTable,
           2,
           3,
           2,
           0.0,
           0.65,
           1,
           2,
           false,
           {Extra::kDeskLamp, Extra::kDeskLamp, Extra::kNone}},
          {C::kDesk, 5, 6, 3, 0.0, 0.75, 0, 1, false, {Extra::kDeskLamp, Extra::kNone}},
          {C::kDresser, 5, 6, 2, 0.0, 0.9, 1, 1, false, {Extra::kNone, Extra::kDeskLamp}},
          {C::kShelf, 3, 4, 2, 0.0, 0.9, 0, 1},
          {C::kGarbageCan, 2, 2, 2, 0.0, 0.45, 0, 1},
          {C::kLaundryHamper, 2, 2, 2, 0.0, 0.6, 0, 1},
          {C::kArmChair, 4, 4, 4, 0.0, 0.55, 0, 1},
          {C::kFloorLamp, 2, 2, 2, 0.0, 1.7, 0, 1},
          {C::kDrawer, 2, 2, 2, 0.0, 0.75, 0, 1},
      },
      // bathroom
      {
          {C::kToilet, 2, 2, 3, 0.0, 0.75, 1, 1},
          {C::kSink, 3, 3, 2, 0.0, 0.75, 1, 1, false, {Extra::kSink}},
          {C::kCounterTop, 4, 5, 2, 0.0, 0.9, 1, 1, false, {Extra::kNone}, 0.5},
          {C::kBathtubBasin, 6, 7, 3, 0.0, 0.55, 0, 1},
          {C::kTowelHolder, 2, 2, 1, 1.1, 1.2, 0, 1},
          {C::kHandTowelHolder, 2, 2, 1, 1.0, 1.1, 0, 1},
          {C::kToiletPaperHanger, 1, 1, 1, 0.65, 0.75, 0, 1},
          {C::kGarbageCan, 2, 2, 2, 0.0, 0.45, 0, 1},
          {C::kDrawer, 2, 2, 2, 0.0, 0.75, 0, 1},
          {C::kShelf, 2, 3, 1, 0.9, 1.0, 0, 1},
          {C::kCabinet, 2, 2, 2, 0.0, 0.9, 0, 1},
      },
  }};
  return ForRoomKind(kUnits, kind);
}

// a unit's placement: footprint cells and the wall it backs onto (-1: middle)
struct Placed {
  const UnitDef* def;
  int gx0, gz0, gx1, gz1;
  int wall;
  Extra extra;
  bool upper;
};

// occupancy of the room grid: 0 free, 1 furniture, 2 keep clear (fronts, door)
class Grid {
 public:
  Grid(int w, int d) : w_(w), d_(d), cells_(static_cast<size_t>(w * d), 0) {}
  int w() const { return w_; }
  int d() const { return d_; }
  bool In(int x, int z) const { return x >= 0 && z >= 0 && x < w_ && z < d_; }
  int& At(int x, int z) { return cells_[static_cast<size_t>(z * w_ + x)]; }
  int At(int x, int z) const { return cells_[static_cast<size_t>(z * w_ + x)]; }

 private:
  int w_, d_;
  std::vector<int> cells_;
};

// footprint of a wall unit of width w, depth d at offset t along wall s
Placed WallPlacement(const UnitDef& u, int s, int t, int w, const Grid& g) {
  const int d = u.depth;
  switch (s) {
    case 0:
      return {&u, t, 0, t + w - 1, d - 1, s, Extra::kNone, false};
    case 1:
      return {&u, g.w() - d, t, g.w() - 1, t + w - 1, s, Extra::kNone, false};
    case 2:
      return {&u, t, g.d() - d, t + w - 1, g.d() - 1, s, Extra::kNone, false};
    default:
      return {&u, 0, t, d - 1, t + w - 1, s, Extra::kNone, false};
  }
}

// the cells in front of a placed unit (one row towards the room), or its ring if in the middle
std::vector<std::pair<int, int>> FrontCells(const Placed& p, int ring) {
  std::vector<std::pair<int, int>> out;
  for (int x = p.gx0 - ring; x <= p.gx1 + ring; ++x) {
    for (int z = p.gz0 - ring; z <= p.gz1 + ring; ++z) {
      const bool inside = x >= p.gx0 && x <= p.gx1 && z >= p.gz0 && z <= p.gz1;
      if (inside) continue;
      bool front = p.wall < 0;
      if (p.wall == 0) front = z == p.gz1 + 1 && x >= p.gx0 && x <= p.gx1;
      if (p.wall == 1) front = x == p.gx0 - 1 && z >= p.gz0 && z <= p.gz1;
      if (p.wall == 2) front = z == p.gz0 - 1 && x >= p.gx0 && x <= p.gx1;
      if (p.wall == 3) front = x == p.gx1 + 1 && z >= p.gz0 && z <= p.gz1;
      if (front) out.push_back({x, z});
    }
  }
  return out;
}

bool TryPlace(const Placed& p, int ring, Grid* g) {
  for (int x = p.gx0; x <= p.gx1; ++x) {
    for (int z = p.gz0; z <= p.gz1; ++z) {
      if (!g->In(x, z) || g->At(x, z) != 0) return false;
    }
  }
  const auto front = FrontCells(p, ring);
  for (const auto& [x, z] : front) {
    if (!g->In(x, z) || g->At(x, z) == 1) return false;
  }
  for (int x = p.gx0; x <= p.gx1; ++x) {
    for (int z = p.gz0; z <= p.gz1; ++z) g->At(x, z) = 1;
  }
  for (const auto& [x, z] : front) g->At(x, z) = 2;
  return true;
}

// world yaw of a unit facing into the room from wall s
double FacingYaw(int wall) {
  static constexpr double kYaw[4] = {0.0, 270.0, 180.0, 90.0};
  return wall < 0 ? 0.0 : kYaw[wall];
}

// maps (u along the wall from the unit's first cell edge, v out from the wall) to world x, z
struct UnitFrame {
  Placed p;
  double x0, z0, x1, z1;  // footprint bounds in metres
  Vec3 At(double u, double v, double y) const {
    switch (p.wall) {
      case 0:
        return {x0 + u, y, z0 + v};
      case 1:
        return {x1 - v, y, z0 + u};
      case 2:
        return {x0 + u, y, z1 - v};
      case 3:
        return {x0 + v, y, z0 + u};
      default:
        return {x0 + u, y, z0 + v};
    }
  }
  // world extents of a local (along, out) size
  Vec3 Size(double su, double sy, double sv) const {
    return (p.wall == 1 || p.wall == 3) ? Vec3{sv, sy, su} : Vec3{su, sy, sv};
  }
  double along() const { return (p.wall == 1 || p.wall == 3) ? z1 - z0 : x1 - x0; }
  double out() const { return (p.wall == 1 || p.wall == 3) ? x1 - x0 : z1 - z0; }
};

void Add(ObjectClass cls, const Vec3& c, const Vec3& e, double yaw, const std::string& parent, SceneSpec* s) {
  ObjectSpec o;
  o.cls = cls;
  o.center = {Mm(c.x), Mm(c.y), Mm(c.z)};
  o.extents = {Mm(e.x), Mm(e.y), Mm(e.z)};
  o.yaw = yaw;
  o.parent_id = parent;
  o.id = MakeObjectId(cls, o.center, s->objects);
  s->objects.push_back(std::move(o));
}

// the furniture box and what stands on or around it
void Materialize(const Placed& p, Rng* rng, SceneSpec* s) {
  constexpr double kMargin = 0.03;
  const double half = kGridSize / 2;
  UnitFrame f{p, p.gx0 * kGridSize - half + kMargin, p.gz0 * kGridSize - half + kMargin,
              p.gx1 * kGridSize + half - kMargin, p.gz1 * kGridSize + half - kMargin};
  const UnitDef& u = *p.def;
  const double yaw = FacingYaw(p.wall);
  const Vec3 center{(f.x0 + f.x1) / 2, (u.y_lo + u.y_hi) / 2, (f.z0 + f.z1) / 2};
  Add(u.cls, center, {f.x1 - f.x0, u.y_hi - u.y_lo, f.z1 - f.z0}, yaw, "", s);
  const std::string base = s->objects.back().id;
  const double top = u.y_hi;
  auto on_top = [&](ObjectClass cls, double at_u, double su, double sy, double sv,
                    const std::string& parent) {
    // back against the wall, at along-position at_u (centre)
    Add(cls, f.At(at_u, 0.02 + sv / 2, top + sy / 2), f.Size(su, sy, sv), yaw, parent, s);
  };
  switch (p.extra) {
    case Extra::kSink: {
      const double bu = f.along() - 0.2, bv = f.out() - 0.22;
      Add(C::kSinkBasin, f.At(f.along() / 2, 0.17 + bv / 2, top + 0.09), f.Size(bu, 0.18, bv), yaw, "", s);
      Add(C::kFaucet, f.At(f.along() / 2, 0.07, top + 0.12 + 0.06), f.Size(0.12, 0.24, 0.1), yaw, "", s);
      break;
    }
    case Extra::kStove: {
      // two burners side by side (plus two behind if the counter is deep enough)
      const int rows = f.out() > 0.6 ? 2 : 1;
      for (int r = 0; r < rows; ++r) {
        for (int c = 0; c < 2; ++c) {
          const double bu = f.along() * (c == 0 ? 0.27 : 0.73);
          const double bv = f.out() * (rows == 1 ? 0.5 : (r == 0 ? 0.3 : 0.72));
          Add(C::kStoveBurner, f.At(bu, bv, top + 0.01), f.Size(0.28, 0.02, 0.28), yaw, base, s);
        }
      }
      break;
    }
    case Extra::kMicrowave:
      on_top(C::kMicrowave, rng->Chance(0.5) ? 0.3 : f.along() - 0.3, 0.5, 0.3, 0.4, base);
      break;
    case Extra::kCoffeeMachine:
      on_top(C::kCoffeeMachine, rng->Chance(0.5) ? 0.22 : f.along() - 0.22, 0.3, 0.4, 0.3, base);
      break;
    case Extra::kToaster:
      on_top(C::kToaster, rng->Chance(0.5) ? 0.2 : f.along() - 0.2, 0.28, 0.2, 0.18, base);
      break;
    case Extra::kTelevision:
      on_top(C::kTelevision, f.along() / 2, std::min(1.1, f.along() - 0.1), 0.65, 0.08, base);
      break;
    case Extra::kDeskLamp:
      on_top(C::kDeskLamp, rng->Chance(0.5) ? 0.16 : f.along() - 0.16, 0.22, 0.45, 0.22, base);
      break;
    case Extra::kNone:
      break;
  }
  if (p.upper) {
    // wall cabinets 0.5 m wide over the counter, clear of what stands on it
    const int n = std::max(1, static_cast<int>(f.along() / 0.6));
    for (int i = 0; i < n; ++i) {
      const double cu = f.along() * (i + 0.5) / n;
      Add(C::kCabinet, f.At(cu, 0.18, 1.55), f.Size(0.5, 0.6, 0.34), yaw, "", s);
    }
  }
}

// the largest 4-connected set of free cells
std::vector<GridCell> LargestComponent(const Grid& g) {
  std::vector<int> comp(static_cast<size_t>(g.w() * g.d()), -1);
  std::vector<GridCell> best;
  int id = 0;
  for (int z = 0; z < g.d(); ++z) {
    for (int x = 0; x < g.w(); ++x) {
      if (g.At(x, z) == 1 || comp[static_cast<size_t>(z * g.w() + x)] >= 0) continue;
      std::vector<GridCell> cells;
      std::deque<GridCell> q{{x, z}};
      comp[static_cast<size_t>(z * g.w() + x)] = id;
      while (!q.empty()) {
        const GridCell c = q.front();
        q.pop_front();
        cells.push_back(c);
        static constexpr int kD[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
        for (const auto& d : kD) {
          const int nx = c.gx + d[0], nz = c.gz + d[1];
          if (!g.In(nx, nz) || g.At(nx, nz) == 1) continue;
          int& k = comp[static_cast<size_t>(nz * g.w() + nx)];
          if (k >= 0) continue;
          k = id;
          q.push_back({nx, nz});
        }
      }
      if (cells.size() > best.size()) best = std::move(cells);
      ++id;
    }
  }
  return best;
}

bool Touches(const Placed& p, const std::vector<GridCell>& reachable, const Grid& g) {
  std::vector<char> r(static_cast<size_t>(g.w() * g.d()), 0);
  for (const GridCell& c : reachable) r[static_cast<size_t>(c.gz * g.w() + c.gx)] = 1;
  for (int x = p.gx0 - 1; x <= p.gx1 + 1; ++x) {
    for (int z = p.gz0 - 1; z <= p.gz1 + 1; ++z) {
      if (g.In(x, z) && r[static_cast<size_t>(z * g.w() + x)]) return true;
    }
  }
  return false;
}

// one attempt at a layout; false if a required unit did not fit
bool TryLayout(const LayoutId& id, Rng* rng, SceneSpec* out) {
  static constexpr int kSize[kNumRoomKinds][2] = {{13, 18}, {15, 20}, {14, 18}, {10, 13}};
  const int k = static_cast<int>(id.kind);
  Grid g(rng->Int(kSize[k][0], kSize[k][1]), rng->Int(kSize[k][0], kSize[k][1]));
  // the door: three cells kept clear on one wall
  {
    const int s = rng->Int(0, 3);
    const int len = (s % 2 == 0) ? g.w() : g.d();
    const int t = rng->Int(1, len - 4);
    for (int i = t; i < t + 3; ++i) {
      for (int j = 0; j < 2; ++j) {
        const int x = s == 0 || s == 2 ? i : (s == 1 ? g.w() - 1 - j : j);
        const int z = s == 1 || s == 3 ? i : (s == 0 ? j : g.d() - 1 - j);
        g.At(x, z) = 2;
      }
    }
  }
  std::vector<Placed> placed;
  for (const UnitDef& u : UnitsOf(id.kind)) {
    const int n = rng->Int(u.n_min, u.n_max);
    for (int i = 0; i < n; ++i) {
      bool ok = false;
      for (int attempt = 0; attempt < 60 && !ok; ++attempt) {
        const int w = rng->Int(u.w_min, u.w_max);
        Placed p{};
        if (u.middle) {
          const int x = rng->Int(u.depth, g.w() - w - u.depth);
          const int z = rng->Int(u.depth, g.d() - u.depth - u.depth);
          p = {&u, x, z, x + w - 1, z + u.depth - 1, -1, Extra::kNone, false};
        } else {
          const int s = rng->Int(0, 3);
          const int len = (s % 2 == 0) ? g.w() : g.d();
          p = WallPlacement(u, s, rng->Int(0, len - w), w, g);
        }
        ok = TryPlace(p, u.middle ? 2 : 1, &g);
        if (ok) {
          p.extra = rng->Pick(u.extras);
          p.upper =
              (p.extra == Extra::kNone || p.extra == Extra::kMicrowave) && rng->Chance(u.upper_cabinets);
          placed.push_back(p);
        }
      }
      if (!ok && i < u.n_min) return false;
    }
  }
  // drop furniture the agent cannot reach; the required pieces must stay
  std::vector<GridCell> reachable = LargestComponent(g);
  std::vector<Placed> kept;
  for (const Placed& p : placed) {
    if (Touches(p, reachable, g))
      kept.push_back(p);
    else if (p.def->n_min > 0)
      return false;
  }
  if (reachable.size() < 30) return false;
  std::sort(reachable.begin(), reachable.end(),
            [](const GridCell& a, const GridCell& b) { return a.gz != b.gz ? a.gz < b.gz : a.gx < b.gx; });
  out->name = LayoutName(id);
  out->reachable = reachable;
  out->objects.clear();
  for (const Placed& p : kept) Materialize(p, rng, out);
  bool lamp = false;
  for (const ObjectSpec& o : out->objects) lamp |= HasFlags(o.cls, kLightSource);
  if ((id.kind == RoomKind::kLivingRoom || id.kind == RoomKind::kBedroom) && !lamp) return false;
  out->agent = {reachable[reachable.size() / 2], 0, 30};
  return true;
}

}  // namespace

std::string MakeObjectId(ObjectClass cls, const Vec3& c, const std::vector<ObjectSpec>& taken) {
  char buf[96];
  std::snprintf(buf, sizeof(buf), "%s|%+06.2f|%+06.2f|%+06.2f", ClassName(cls), c.x, c.y, c.z);
  std::string id = buf;
  for (int k = 2;; ++k) {
    bool dup = false;
    for (const ObjectSpec& o : taken) dup |= o.id == id;
    if (!dup) return id;
    id = absl::StrCat(buf, "_", k);
  }
}

absl::StatusOr<SceneSpec> GenerateLayout(const LayoutId& layout) {
  if (layout.index < 0 || layout.index >= kTrainLayouts + kHeldOutLayouts ||
      static_cast<int>(layout.kind) >= kNumRoomKinds) {
    return absl::InvalidArgumentError(absl::StrCat("layout index ", layout.index, " is outside [0, ",
                                                   kTrainLayouts + kHeldOutLayouts, ")"));
  }
  SceneSpec spec;
  for (int attempt = 0; attempt < 200; ++attempt) {
    Rng rng(MixSeed(MixSeed(0x6c61796f7574ull, static_cast<uint64_t>(layout.kind)),
                    static_cast<uint64_t>(layout.index) * 1000 + static_cast<uint64_t>(attempt)));
    if (TryLayout(layout, &rng, &spec)) return spec;
  }
  return absl::InternalError(absl::StrCat("no layout fits for ", LayoutName(layout)));
}

}  // namespace embert::sim::procgen
