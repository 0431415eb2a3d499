#include "embert/sim/render/world_scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <utility>

#include "embert/sim/layout.h"

namespace embert::sim::render {
namespace {

// ALFRED's agent: the camera stands this far above the floor
constexpr double kEyeAboveFloor = 1.576;
constexpr float kWallThickness = 0.1f;

float SnapYaw(double yaw) {
  double y = std::fmod(yaw, 360.0);
  if (y < 0) y += 360.0;
  return static_cast<float>(std::fmod(std::round(y / 90.0) * 90.0, 360.0));
}

RenderInstance Piece(const char* name, float x, float y, float z, float ex, float ey, float ez) {
  RenderInstance r;
  r.class_name = name;
  r.center = {x, y, z};
  r.extents = {ex, ey, ez};
  return r;
}

// A blocked cell farther than this from every object's footprint is blocked by
// the building itself (an inner wall, the narrow end of an L-shaped room): the
// scene has no object there, so the cell is drawn as wall. Cells that an object
// blocks (AI2-THOR keeps the agent about a cell from furniture) stay open floor.
constexpr double kStructuralMargin = 0.6;

// Distance in the floor plane from (x, z) to the object's axis-aligned box.
double FootprintDistance(const Object& o, double x, double z) {
  const Vec3 nearest = Box3::FromCenter(o.center, o.extents).Clamp({x, o.center.y, z});
  return std::hypot(nearest.x - x, nearest.z - z);
}

// Wall columns, floor to ceiling, over every structural blocked cell inside the
// room's rectangle: one box per run of such cells along x.
void AddStructuralWalls(const World& world, const std::vector<GridCell>& reachable, float floor_y,
                        float top_y, RoomGeometry* room) {
  std::set<std::pair<int, int>> free;
  for (const GridCell& c : reachable) free.insert({c.gz, c.gx});
  auto structural = [&](int gx, int gz) {
    if (free.count({gz, gx})) return false;
    const double x = gx * kGridSize, z = gz * kGridSize;
    for (const Object& o : world.objects()) {
      if (!o.removed && FootprintDistance(o, x, z) <= kStructuralMargin) return false;
    }
    return true;
  };
  // cells whose centres lie inside the walls' inner faces
  const int x0 = static_cast<int>(std::ceil(room->min_x / kGridSize));
  const int x1 = static_cast<int>(std::floor(room->max_x / kGridSize));
  const int z0 = static_cast<int>(std::ceil(room->min_z / kGridSize));
  const int z1 = static_cast<int>(std::floor(room->max_z / kGridSize));
  const float h = top_y - floor_y, cy = (floor_y + top_y) / 2, cell = static_cast<float>(kGridSize);
  ForEachRunAlongX(x0, z0, x1, z1, structural, [&](int gx, int end, int gz) {
    const float cx = static_cast<float>((gx + end) * kGridSize / 2);
    room->shell.push_back(
        Piece("Wall", cx, cy, static_cast<float>(gz * kGridSize), (end - gx + 1) * cell, h, cell));
  });
}

// furniture and fixtures face the nearest reachable cell
void FaceNearestReachableCell(const World& world, const std::vector<GridCell>& reachable,
                              RoomGeometry* room) {
  for (const Object& o : world.objects()) {
    if (o.removed || o.Is(kPickupable) || reachable.empty()) continue;
    double best = std::numeric_limits<double>::max(), dx = 0, dz = 1;
    for (const GridCell& c : reachable) {
      const double ex = c.gx * kGridSize - o.center.x, ez = c.gz * kGridSize - o.center.z;
      const double dist = ex * ex + ez * ez;
      if (dist < best) {
        best = dist;
        dx = ex;
        dz = ez;
      }
    }
    room->facing[o.handle] = SnapYaw(std::atan2(dx, dz) * 180.0 / 3.14159265358979323846);
  }
}

}  // namespace

RoomGeometry BuildRoomGeometry(const World& world, const std::vector<GridCell>& reachable) {
  RoomGeometry room;
  float lo_x = std::numeric_limits<float>::max(), hi_x = -lo_x;
  float lo_z = lo_x, hi_z = hi_x;
  auto grow = [&](double x0, double x1, double z0, double z1) {
    lo_x = std::min(lo_x, static_cast<float>(x0));
    hi_x = std::max(hi_x, static_cast<float>(x1));
    lo_z = std::min(lo_z, static_cast<float>(z0));
    hi_z = std::max(hi_z, static_cast<float>(z1));
  };
  const double half = kGridSize * 0.5;
  for (const GridCell& c : reachable) {
    grow(c.gx * kGridSize - half, c.gx * kGridSize + half, c.gz * kGridSize - half, c.gz * kGridSize + half);
  }
  double floor_y = world.camera_height() - kEyeAboveFloor, top_y = floor_y + 2.6;
  for (const Object& o : world.objects()) {
    if (o.removed) continue;
    grow(o.center.x - o.extents.x / 2, o.center.x + o.extents.x / 2, o.center.z - o.extents.z / 2,
         o.center.z + o.extents.z / 2);
    floor_y = std::min(floor_y, o.center.y - o.extents.y / 2);
    top_y = std::max(top_y, o.center.y + o.extents.y / 2 + 0.05);
  }
  if (lo_x > hi_x) {  // nothing at all: a small room around the camera
    const Vec3 cam = world.CameraPosition();
    grow(cam.x - 1, cam.x + 1, cam.z - 1, cam.z + 1);
  }
  lo_x -= 0.02f;
  lo_z -= 0.02f;
  hi_x += 0.02f;
  hi_z += 0.02f;
  room.min_x = lo_x;
  room.max_x = hi_x;
  room.min_z = lo_z;
  room.max_z = hi_z;
  const float w = hi_x - lo_x + 2 * kWallThickness, d = hi_z - lo_z + 2 * kWallThickness;
  const float cx = (lo_x + hi_x) / 2, cz = (lo_z + hi_z) / 2;
  const auto fy = static_cast<float>(floor_y), ty = static_cast<float>(top_y);
  const float h = ty - fy, cy = (fy + ty) / 2;
  const float t = kWallThickness;
  room.shell.push_back(Piece("Floor", cx, fy - t / 2, cz, w, t, d));
  room.shell.push_back(Piece("Ceiling", cx, ty + t / 2, cz, w, t, d));
  room.shell.push_back(Piece("Wall", lo_x - t / 2, cy, cz, t, h, d));
  room.shell.push_back(Piece("Wall", hi_x + t / 2, cy, cz, t, h, d));
  room.shell.push_back(Piece("Wall", cx, cy, lo_z - t / 2, w, h, t));
  room.shell.push_back(Piece("Wall", cx, cy, hi_z + t / 2, w, h, t));
  AddStructuralWalls(world, reachable, fy, ty, &room);

  FaceNearestReachableCell(world, reachable, &room);
  return room;
}

namespace {

// Surfaces whose boxes (class extents at the id's position) may reach above
// what stands on them: they are drawn lower, so a mug on a table is drawn on
// the table, not inside it (the World's boxes overlap).
bool IsSolidSurface(ObjectClass c) {
  switch (c) {
    case ObjectClass::kCounterTop:
    case ObjectClass::kDiningTable:
    case ObjectClass::kCoffeeTable:
    case ObjectClass::kSideTable:
    case ObjectClass::kDesk:
    case ObjectClass::kDresser:
    case ObjectClass::kTVStand:
    case ObjectClass::kBed:
    case ObjectClass::kSofa:
    case ObjectClass::kArmChair:
    case ObjectClass::kOttoman:
    case ObjectClass::kChair:
    case ObjectClass::kFootstool:
    case ObjectClass::kCart:
    case ObjectClass::kShelf:
      return true;
    default:
      return false;
  }
}

// Height of the surface things rest on, as a fraction of the box (the seat of
// the chair and sofa meshes, the mattress of the bed); 1 for tops.
double SurfaceFraction(ObjectClass c) {
  switch (c) {
    case ObjectClass::kSofa:
      return 0.55;  // the top of the seat cushion
    case ObjectClass::kArmChair:
      return 0.5;
    case ObjectClass::kChair:
      return 0.55;
    case ObjectClass::kBed:
      return 0.4;
    default:
      return 1.0;
  }
}

// Hollow receptacles whose contents rest on an inner floor, and that floor's
// height as a fraction of the box (the thickest floor of their meshes).
constexpr double kContainerFloor = 0.13;
bool IsContainer(ObjectClass c) {
  switch (c) {
    case ObjectClass::kFridge:
    case ObjectClass::kCabinet:
    case ObjectClass::kDrawer:
    case ObjectClass::kMicrowave:
    case ObjectClass::kSafe:
    case ObjectClass::kSink:
    case ObjectClass::kSinkBasin:
    case ObjectClass::kBathtub:
    case ObjectClass::kBathtubBasin:
    case ObjectClass::kGarbageCan:
    case ObjectClass::kLaundryHamper:
    case ObjectClass::kBox:
      return true;
    default:
      return false;
  }
}

// The walls of the hollow meshes, as a fraction of the box (the thickest
// side wall or back of Fridge ... Safe, Sink, Bathtub, GarbageCan).
constexpr double kContainerWall = 0.12;

// A container drawn with its class's typical extents at an ALFRED id's
// position can be smaller than THOR's, or off-centre: what it holds would
// stand in its walls (an apple at the side of a microwave, an egg at the back
// of a basin) and not show through its opening. The drawn box grows in x and
// z, keeping the side away from the contents, until the contents lie inside
// its walls.
void FitAroundContents(const World& world, const Object& o, const std::vector<ObjectHandle>& held,
                       RenderInstance* r) {
  const bool quarter = std::fmod(r->yaw_deg, 180.0f) != 0.0f;
  // world x and z: [axis] -> index into the local extents
  const int local[2] = {quarter ? 2 : 0, quarter ? 0 : 2};
  const int world_axis[2] = {0, 2};
  for (int a = 0; a < 2; ++a) {
    double lo = 1e18, hi = -1e18;
    for (ObjectHandle c : held) {
      const Object* k = world.Get(c);
      if (k == nullptr || k->removed || k->held) continue;
      const double kc = a == 0 ? k->center.x : k->center.z;
      const double kh = (a == 0 ? k->extents.x : k->extents.z) / 2;
      lo = std::min(lo, kc - kh - 0.01);
      hi = std::max(hi, kc + kh + 0.01);
    }
    if (lo > hi) return;
    double c = r->center[world_axis[a]], w = r->extents[local[a]];
    for (int it = 0; it < 3; ++it) {
      const double m = kContainerWall * w;
      const double b0 = std::min(c - w / 2, lo - m), b1 = std::max(c + w / 2, hi + m);
      c = (b0 + b1) / 2;
      w = b1 - b0;
    }
    r->center[world_axis[a]] = static_cast<float>(c);
    r->extents[local[a]] = static_cast<float>(w);
  }
  // a door in front: THOR's contents stand behind the opening, so the box
  // moves back (never forward) until its door is just in front of them
  if (!o.Is(kOpenable) || o.cls == ObjectClass::kDrawer || o.cls == ObjectClass::kBox) return;
  const double t = r->yaw_deg * 3.14159265358979323846 / 180.0;
  const double fx = std::round(std::sin(t)), fz = std::round(std::cos(t));
  double front = -1e18;
  for (ObjectHandle c : held) {
    const Object* k = world.Get(c);
    if (k == nullptr || k->removed || k->held) continue;
    front =
        std::max(front, fx * k->center.x + fz * k->center.z + (fx != 0 ? k->extents.x : k->extents.z) / 2);
  }
  const double depth = r->extents[2];
  const double box_front = fx * r->center[0] + fz * r->center[2] + depth / 2;
  const double back = box_front - (front + kContainerWall * depth);
  if (front > -1e17 && back > 0) {
    r->center[0] -= static_cast<float>(fx * back);
    r->center[2] -= static_cast<float>(fz * back);
  }
}

bool TypicalFurniture(const Object& o, const RoomGeometry& room) {
  if (!room.facing.contains(o.handle)) return false;
  const ObjectClassInfo& info = ClassInfo(o.cls);
  return std::fabs(o.extents.x - info.extents[0]) < 1e-6 && std::fabs(o.extents.y - info.extents[1]) < 1e-6 &&
         std::fabs(o.extents.z - info.extents[2]) < 1e-6;
}

// Half extents of the drawn box along world x and z.
std::array<double, 2> DrawnHalfXZ(const Object& o, const RoomGeometry& room) {
  auto f = room.facing.find(o.handle);
  const bool quarter = f != room.facing.end() && std::fmod(f->second, 180.0f) != 0.0f;
  if (quarter && TypicalFurniture(o, room)) return {o.extents.z / 2, o.extents.x / 2};
  return {o.extents.x / 2, o.extents.z / 2};
}

// What a container holds for drawing: its contents, and for open-top ones
// (basins, tubs, bins) also loose objects inside their footprint below their
// rim (a sponge at the bottom of a tub that the class-typical box floats
// above). Objects the World puts elsewhere are not taken.
std::vector<ObjectHandle> ContentsOf(const World& world, const Object& o, const RoomGeometry& room) {
  std::vector<ObjectHandle> out;
  for (ObjectHandle c : o.contents) {
    const Object* k = world.Get(c);
    if (k != nullptr && !k->removed && !k->held) out.push_back(c);
  }
  if (o.Is(kOpenable)) return out;
  const auto half = DrawnHalfXZ(o, room);
  const double top = o.center.y + o.extents.y / 2, bottom = o.center.y - o.extents.y / 2;
  for (const Object& k : world.objects()) {
    if (k.removed || k.held || k.parent != kNoObject || !k.Is(kPickupable)) continue;
    const double kb = k.center.y - k.extents.y / 2;
    if (std::fabs(k.center.x - o.center.x) < half[0] && std::fabs(k.center.z - o.center.z) < half[1] &&
        kb < top && kb > bottom - 0.3) {
      out.push_back(k.handle);
    }
  }
  return out;
}

// A piece of a counter slab in the floor plane.
struct SlabRect {
  float x0, x1, z0, z1;
};

// The piece `q` minus `cut`, as up to four strips appended to `next` (`q`
// itself when they do not overlap); `across_depth` widens the cut over the
// piece's whole depth, its shorter side (x when `depth_along_x`).
void CutSlab(const SlabRect& q, const SlabRect& cut, bool across_depth, bool depth_along_x,
             std::vector<SlabRect>* next) {
  if (cut.x1 <= q.x0 || cut.x0 >= q.x1 || cut.z1 <= q.z0 || cut.z0 >= q.z1) {
    next->push_back(q);
    return;
  }
  SlabRect c = cut;
  if (across_depth) {
    if (depth_along_x) {
      c.x0 = std::min(c.x0, q.x0);
      c.x1 = std::max(c.x1, q.x1);
    } else {
      c.z0 = std::min(c.z0, q.z0);
      c.z1 = std::max(c.z1, q.z1);
    }
  }
  // left and right strips at full depth, front and back strips between them
  if (c.x0 > q.x0) next->push_back({q.x0, c.x0, q.z0, q.z1});
  if (c.x1 < q.x1) next->push_back({c.x1, q.x1, q.z0, q.z1});
  const float mx0 = std::max(q.x0, c.x0), mx1 = std::min(q.x1, c.x1);
  if (c.z0 > q.z0) next->push_back({mx0, mx1, q.z0, c.z0});
  if (c.z1 < q.z1) next->push_back({mx0, mx1, c.z1, q.z1});
}

// A counter slab with holes where sinks sit in it (THOR's counters are cut
// around their basins) or bins stand under it, and where a container passes through its top (a
// microwave built in under it, a fridge beside it whose box reaches into it):
// the drawn box minus each such footprint, as up to four boxes per cut, all
// with the counter's handle. `drawn` are the other instances as drawn.
void AddCounterAroundSinks(const World& world, const RoomGeometry& room,
                           const std::vector<RenderInstance>& drawn, size_t first, const RenderInstance& r,
                           std::vector<RenderInstance>* out) {
  const float hx = std::fmod(r.yaw_deg, 180.0f) != 0.0f ? r.extents[2] / 2 : r.extents[0] / 2;
  const float hz = std::fmod(r.yaw_deg, 180.0f) != 0.0f ? r.extents[0] / 2 : r.extents[2] / 2;
  std::vector<SlabRect> pieces = {{r.center[0] - hx, r.center[0] + hx, r.center[2] - hz, r.center[2] + hz}};
  const float top = r.center[1] + r.extents[1] / 2;
  const bool depth_along_x = hx < hz;
  const float floor_top = room.shell.empty() ? -1e9f : room.shell[0].center[1] + room.shell[0].extents[1] / 2;
  for (size_t i = first; i < drawn.size(); ++i) {
    const RenderInstance& d = drawn[i];
    const Object* s = world.Get(d.handle);
    if (s == nullptr || d.camera_attached || !d.visible) continue;
    const float d_bottom = d.center[1] - d.extents[1] / 2, d_top = d.center[1] + d.extents[1] / 2;
    // open-top containers under or in the slab (sinks, basins, bins: THOR's
    // stand in front of a counter, not under it)
    const bool sink = IsContainer(s->cls) && !s->Is(kOpenable);
    if (sink && d_bottom > top) continue;  // a sink above the slab cuts nothing
    if (!sink && !(IsContainer(s->cls) && d_bottom < top - 0.02f && d_top > top + 0.02f)) continue;
    // the hole spans the box as drawn and as the World has it (a microwave
    // drawn back from its id keeps its front clear of the slab)
    const bool quarter = std::fmod(d.yaw_deg, 180.0f) != 0.0f;
    const float dx = (quarter ? d.extents[2] : d.extents[0]) / 2;
    const float dz = (quarter ? d.extents[0] : d.extents[2]) / 2;
    const auto wh = DrawnHalfXZ(*s, room);
    const SlabRect cut = {std::min(d.center[0] - dx, static_cast<float>(s->center.x - wh[0])),
                          std::max(d.center[0] + dx, static_cast<float>(s->center.x + wh[0])),
                          std::min(d.center[2] - dz, static_cast<float>(s->center.z - wh[1])),
                          std::max(d.center[2] + dz, static_cast<float>(s->center.z + wh[1]))};
    // one standing on the floor through the slab (a fridge) ends the counter:
    // it is cut across its whole depth there, not holed
    const bool stands = !sink && d_bottom < floor_top + 0.1f;
    std::vector<SlabRect> next;
    for (const SlabRect& q : pieces) CutSlab(q, cut, stands, depth_along_x, &next);
    pieces = std::move(next);
  }
  for (const SlabRect& p : pieces) {
    if (p.x1 - p.x0 < 0.01f || p.z1 - p.z0 < 0.01f) continue;
    RenderInstance piece = r;
    piece.yaw_deg = 0;
    piece.center[0] = (p.x0 + p.x1) / 2;
    piece.center[2] = (p.z0 + p.z1) / 2;
    piece.extents = {p.x1 - p.x0, r.extents[1], p.z1 - p.z0};
    out->push_back(std::move(piece));
  }
}

// Cabinets and drawers drawn with class-typical boxes give way to a
// container standing on the floor that they overlap (a fridge, a bin, a
// hamper): THOR's do not interpenetrate, and the container's box is the one
// its contents anchor. The overlap is removed along the axis where it is
// smaller, keeping at least 40% of the cabinet.
void YieldToFloorContainers(const World& world, float floor_top, std::vector<RenderInstance>* drawn,
                            size_t first) {
  struct Box {
    float x0, x1, z0, z1;
  };
  auto box_of = [](const RenderInstance& r) {
    const bool quarter = std::fmod(r.yaw_deg, 180.0f) != 0.0f;
    const float hx = (quarter ? r.extents[2] : r.extents[0]) / 2;
    const float hz = (quarter ? r.extents[0] : r.extents[2]) / 2;
    return Box{r.center[0] - hx, r.center[0] + hx, r.center[2] - hz, r.center[2] + hz};
  };
  for (size_t i = first; i < drawn->size(); ++i) {
    RenderInstance& cab = (*drawn)[i];
    const Object* co = world.Get(cab.handle);
    if (co == nullptr || cab.camera_attached ||
        (co->cls != ObjectClass::kCabinet && co->cls != ObjectClass::kDrawer)) {
      continue;
    }
    for (size_t j = first; j < drawn->size(); ++j) {
      const RenderInstance& c = (*drawn)[j];
      const Object* k = world.Get(c.handle);
      if (j == i || k == nullptr || c.camera_attached || !c.visible || !IsContainer(k->cls) ||
          k->cls == ObjectClass::kCabinet || k->cls == ObjectClass::kDrawer ||
          c.center[1] - c.extents[1] / 2 > floor_top + 0.1f) {
        continue;
      }
      const float c_top = c.center[1] + c.extents[1] / 2;
      if (cab.center[1] - cab.extents[1] / 2 >= c_top) continue;  // hangs above it
      const Box a = box_of(cab), b = box_of(c);
      const float ox = std::min(a.x1, b.x1) - std::max(a.x0, b.x0);
      const float oz = std::min(a.z1, b.z1) - std::max(a.z0, b.z0);
      if (ox <= 0 || oz <= 0) continue;
      const bool quarter = std::fmod(cab.yaw_deg, 180.0f) != 0.0f;
      const bool along_x = ox <= oz;
      const float w = along_x ? a.x1 - a.x0 : a.z1 - a.z0;
      const float cut = along_x ? ox : oz;
      if (w - cut < 0.4f * w) continue;
      // keep the side away from the container
      const float mid_a = along_x ? (a.x0 + a.x1) / 2 : (a.z0 + a.z1) / 2;
      const float mid_b = along_x ? (b.x0 + b.x1) / 2 : (b.z0 + b.z1) / 2;
      const float shift = (mid_b > mid_a ? -cut : cut) / 2;
      const int axis = along_x ? 0 : 2;
      const int local = along_x ? (quarter ? 2 : 0) : (quarter ? 0 : 2);
      cab.center[axis] += shift;
      cab.extents[local] -= cut;
    }
  }
}

// How far each drawer or cabinet is drawn forward (along its facing) so its
// front is not tucked under a counter slab above it, as THOR's fronts are
// flush with the counter's edge; [objects + 1], indexed by handle.
void FrontShifts(const World& world, const RoomGeometry& room, std::vector<std::array<float, 2>>* shift) {
  const auto& objects = world.objects();
  shift->assign(objects.size() + 1, {0.0f, 0.0f});
  for (const Object& o : objects) {
    if (o.removed || (o.cls != ObjectClass::kDrawer && o.cls != ObjectClass::kCabinet)) continue;
    auto f = room.facing.find(o.handle);
    if (f == room.facing.end()) continue;
    const double t = f->second * 3.14159265358979323846 / 180.0;
    const double dx = std::round(std::sin(t)), dz = std::round(std::cos(t));
    auto front = [&](const Object& b) {
      const auto half = DrawnHalfXZ(b, room);
      return dx * b.center.x + dz * b.center.z + (dx != 0 ? half[0] : half[1]);
    };
    const double o_top = o.center.y + o.extents.y / 2;
    double need = 0;
    for (const Object& s : objects) {
      if (s.removed || !IsSolidSurface(s.cls)) continue;
      const bool above = s.center.y - s.extents.y / 2 >= o_top - 0.05;
      const auto hs = DrawnHalfXZ(s, room), ho = DrawnHalfXZ(o, room);
      const bool overlap = std::fabs(s.center.x - o.center.x) < hs[0] + ho[0] &&
                           std::fabs(s.center.z - o.center.z) < hs[1] + ho[1];
      if (above && overlap) need = std::max(need, front(s) + 0.01 - front(o));
    }
    if (need > 0 && need < 0.4) {
      (*shift)[o.handle] = {static_cast<float>(dx * need), static_cast<float>(dz * need)};
    }
  }
}

// The object's box as the World has it, turned to face the room: the class's
// mesh frame for typical furniture, the World's axis-aligned box otherwise.
RenderInstance FacingBox(const Object& o, const RoomGeometry& room) {
  RenderInstance r;
  r.handle = o.handle;
  r.class_name = ClassName(o.cls);
  auto facing = room.facing.find(o.handle);
  r.yaw_deg = facing != room.facing.end() ? facing->second : SnapYaw(o.yaw);
  // a furniture box with the class's typical extents is width x depth in
  // its own frame (a counter along a wall); any other box is the World's
  // axis-aligned one, kept by swapping x and z under a quarter turn
  const bool swap = std::fmod(r.yaw_deg, 180.0f) != 0.0f && !TypicalFurniture(o, room);
  const auto ex = static_cast<float>(o.extents.x), ey = static_cast<float>(o.extents.y),
             ez = static_cast<float>(o.extents.z);
  r.extents = swap ? std::array<float, 3>{ez, ey, ex} : std::array<float, 3>{ex, ey, ez};
  r.center = {static_cast<float>(o.center.x), static_cast<float>(o.center.y), static_cast<float>(o.center.z)};
  return r;
}

// A surface under what stands on it (its contents, or anything over its
// footprint whose bottom is near its top): the box moves down until its top
// is under all of them, keeping its height.
void LowerSurfaceUnderItsLoad(const World& world, const RoomGeometry& room, const Object& o,
                              RenderInstance* r) {
  // seats carry things on the seat, below the top of their backs
  const double top = o.center.y - o.extents.y / 2 + SurfaceFraction(o.cls) * o.extents.y;
  const double band = std::max(0.5 * o.extents.y, 0.15);
  // what it holds rests on it however far below the class-typical top
  // it is (ALFRED's ids place desks and tables by their top, not centre)
  double lowest = top;
  const auto half = DrawnHalfXZ(o, room);
  for (const Object& k : world.objects()) {
    if (k.handle == o.handle || k.removed || k.held) continue;
    const double kb = k.center.y - k.extents.y / 2;
    const bool over =
        std::fabs(k.center.x - o.center.x) < half[0] && std::fabs(k.center.z - o.center.z) < half[1];
    const bool on = k.parent == o.handle && kb >= top - o.extents.y;
    if ((on || (over && kb >= top - band)) && kb < top) lowest = std::min(lowest, kb);
  }
  r->center[1] -= static_cast<float>(top - lowest);
}

// A container drawn around what it holds: down to contents resting lower
// than its inner floor, grown around them, and a basin cut off at its rim.
void FitContainerToContents(const World& world, const Object& o, const std::vector<ObjectHandle>& held,
                            RenderInstance* r) {
  // contents resting lower than its inner floor: the box moves down
  const double floor = o.center.y - o.extents.y / 2 + kContainerFloor * o.extents.y;
  double lowest = floor;
  for (ObjectHandle c : held) {
    const Object* k = world.Get(c);
    lowest = std::min(lowest, k->center.y - k->extents.y / 2);
  }
  r->center[1] -= static_cast<float>(floor - lowest);
  FitAroundContents(world, o, held, r);
  if (o.cls == ObjectClass::kSink || o.cls == ObjectClass::kSinkBasin) {
    // a basin's rim is at its id's height (what it holds rests 5-12 cm
    // below it in ALFRED), not half a class box above: it keeps its
    // floor and ends there, at least 8 cm deep
    const float bottom = r->center[1] - r->extents[1] / 2;
    const float rim = std::max(static_cast<float>(o.center.y), bottom + 0.08f);
    if (rim < bottom + r->extents[1]) {
      r->extents[1] = rim - bottom;
      r->center[1] = bottom + r->extents[1] / 2;
    }
  }
}

// A closed top carries what the World leaves loose on it (a slice on a
// microwave): the box moves down until its top is under them.
void LowerClosedTopUnderLooseObjects(const World& world, const RoomGeometry& room, const Object& o,
                                     RenderInstance* r) {
  const double top = r->center[1] + r->extents[1] / 2;
  const double band = std::min(0.25 * r->extents[1], 0.1);
  const auto half = DrawnHalfXZ(o, room);
  double lowest = top;
  for (const Object& k : world.objects()) {
    if (k.removed || k.held || k.parent != kNoObject || !k.Is(kPickupable)) continue;
    const double kb = k.center.y - k.extents.y / 2;
    if (std::fabs(k.center.x - o.center.x) < half[0] && std::fabs(k.center.z - o.center.z) < half[1] &&
        kb < top && kb >= top - band) {
      lowest = std::min(lowest, kb);
    }
  }
  r->center[1] -= static_cast<float>(top - lowest);
}

// contents: surfaces and containers settle around what they carry
void SettleAroundContents(const World& world, const RoomGeometry& room, const Object& o, RenderInstance* r) {
  if (IsSolidSurface(o.cls)) {
    LowerSurfaceUnderItsLoad(world, room, o, r);
    return;
  }
  if (!IsContainer(o.cls)) return;
  const std::vector<ObjectHandle> held = ContentsOf(world, o, room);
  if (!held.empty()) FitContainerToContents(world, o, held, r);
  if (o.Is(kOpenable) && o.cls != ObjectClass::kDrawer) LowerClosedTopUnderLooseObjects(world, room, o, r);
}

// drawers pulled out from under a counter take their contents along
void FollowFrontShift(const World& world, const std::vector<std::array<float, 2>>& shift, const Object& o,
                      RenderInstance* r) {
  for (const Object* a = &o; a != nullptr; a = world.Get(a->parent)) {
    const auto& d = shift[a->handle];
    if (d[0] != 0.0f || d[1] != 0.0f) {
      r->center[0] += d[0];
      r->center[2] += d[1];
      break;
    }
    if (a->parent == kNoObject) break;
  }
}

// masks: what the instance buffer shows of the object (open, hidden, in the hand)
void SetShownState(const World& world, const Object& o, RenderInstance* r) {
  r->open_fraction = o.open ? 1.0f : 0.0f;
  // closed receptacles hide what they hold
  r->visible = !world.IsEnclosed(o.handle);
  // a class-typical box around the agent's eye is not where THOR has the
  // piece (the agent stands there): it is not drawn, as the World's
  // visibility ignores it
  if (!o.Is(kPickupable) && !o.held) {
    const Vec3 cam = world.CameraPosition();
    const bool quarter = std::fmod(r->yaw_deg, 180.0f) != 0.0f;
    const float hx = (quarter ? r->extents[2] : r->extents[0]) / 2;
    const float hz = (quarter ? r->extents[0] : r->extents[2]) / 2;
    if (std::fabs(cam.x - r->center[0]) < hx && std::fabs(cam.z - r->center[2]) < hz &&
        std::fabs(cam.y - r->center[1]) < r->extents[1] / 2) {
      r->visible = false;
    }
  }
  if (o.held) {
    // in the hand: in the lower right of the view at about a fifth of its
    // width, out of the way of what the agent looks at
    const auto ex = static_cast<float>(o.extents.x), ey = static_cast<float>(o.extents.y),
               ez = static_cast<float>(o.extents.z);
    const float size = std::max({ex, ey, ez});
    const float dist = std::clamp(2.5f * size, 0.3f, 1.5f);
    r->camera_attached = true;
    r->center = {0.5f * dist, -0.55f * dist, dist};
    r->yaw_deg = 0;
    r->extents = {ex, ey, ez};
    r->visible = true;
  }
}

}  // namespace

void BuildRenderScene(const World& world, const RoomGeometry& room, RenderScene* out) {
  // room shell
  out->instances.resize(room.shell.size());
  std::copy(room.shell.begin(), room.shell.end(), out->instances.begin());
  std::vector<std::array<float, 2>> shift;
  FrontShifts(world, room, &shift);
  // furniture and contents, one instance per object; counters wait for the others
  std::vector<RenderInstance> counters;
  for (const Object& o : world.objects()) {
    if (o.removed) continue;
    RenderInstance r = FacingBox(o, room);
    SettleAroundContents(world, room, o, &r);
    FollowFrontShift(world, shift, o, &r);
    SetShownState(world, o, &r);
    if (o.cls == ObjectClass::kCounterTop && !o.held) {
      counters.push_back(std::move(r));
      continue;
    }
    out->instances.push_back(std::move(r));
  }
  const float floor_top = room.shell.empty() ? -1e9f : room.shell[0].center[1] + room.shell[0].extents[1] / 2;
  YieldToFloorContainers(world, floor_top, &out->instances, room.shell.size());
  // counters last: they are cut around the others as drawn
  std::vector<RenderInstance> pieces;
  for (const RenderInstance& c : counters) {
    AddCounterAroundSinks(world, room, out->instances, room.shell.size(), c, &pieces);
  }
  for (RenderInstance& p : pieces) out->instances.push_back(std::move(p));
}

CameraPose CameraOf(const World& world) {
  const Vec3 cam = world.CameraPosition();
  CameraPose pose;
  pose.x = static_cast<float>(cam.x);
  pose.y = static_cast<float>(cam.y);
  pose.z = static_cast<float>(cam.z);
  pose.yaw_deg = static_cast<float>(world.agent().yaw);
  pose.horizon_deg = static_cast<float>(world.agent().horizon);
  return pose;
}

absl::StatusOr<ActionResult> ActWithMask(World& world, const RoomGeometry& room, Renderer& renderer,
                                         ActionType type, const PixelMask& mask, RenderedView* front) {
  RenderScene scene;
  BuildRenderScene(world, room, &scene);
  absl::Status s = renderer.Render(scene, CameraOf(world), front);
  if (!s.ok()) return s;
  Action action;
  action.type = type;
  action.instances = &front->instances;
  action.mask = &mask;
  return world.Act(action);
}

}  // namespace embert::sim::render
