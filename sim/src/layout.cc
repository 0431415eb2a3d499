// Box2D layout: blocked cells for moves, furniture footprints for sight lines.
#include "embert/sim/layout.h"

#include <box2d/box2d.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdint>
#include <set>
#include <utility>

namespace embert::sim {
namespace {

constexpr uint16_t kBlockedBits = 0x1;
constexpr uint16_t kOccluderBits = 0x2;

b2Vec2 Xz(const Vec3& p) { return b2Vec2(static_cast<float>(p.x), static_cast<float>(p.z)); }

}  // namespace

Box3 Box3::FromCenter(const Vec3& c, const Vec3& e) {
  return {{c.x - e.x / 2, c.y - e.y / 2, c.z - e.z / 2}, {c.x + e.x / 2, c.y + e.y / 2, c.z + e.z / 2}};
}

bool Box3::Contains(const Vec3& p) const {
  return p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y && p.z >= lo.z && p.z <= hi.z;
}

Vec3 Box3::Clamp(const Vec3& p) const {
  return {std::clamp(p.x, lo.x, hi.x), std::clamp(p.y, lo.y, hi.y), std::clamp(p.z, lo.z, hi.z)};
}

double SegmentInsideLength(const Vec3& a, const Vec3& b, const Box3& box) {
  // slab test over the three axes
  const double d[3] = {b.x - a.x, b.y - a.y, b.z - a.z};
  const double o[3] = {a.x, a.y, a.z};
  const double lo[3] = {box.lo.x, box.lo.y, box.lo.z};
  const double hi[3] = {box.hi.x, box.hi.y, box.hi.z};
  double t0 = 0.0, t1 = 1.0;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(d[i]) < 1e-12) {
      if (o[i] < lo[i] || o[i] > hi[i]) return 0.0;
      continue;
    }
    double ta = (lo[i] - o[i]) / d[i];
    double tb = (hi[i] - o[i]) / d[i];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 >= t1) return 0.0;
  }
  return (t1 - t0) * std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
}

Layout::Layout(const std::vector<GridCell>& reachable)
    : world_(std::make_unique<b2World>(b2Vec2(0.0f, 0.0f))) {
  int x0 = INT_MAX, x1 = INT_MIN, z0 = INT_MAX, z1 = INT_MIN;
  std::set<std::pair<int, int>> free;
  for (const GridCell& c : reachable) {
    free.insert({c.gz, c.gx});
    x0 = std::min(x0, c.gx);
    x1 = std::max(x1, c.gx);
    z0 = std::min(z0, c.gz);
    z1 = std::max(z1, c.gz);
  }
  if (free.empty()) return;
  x0 -= 2;
  x1 += 2;
  z0 -= 2;
  z1 += 2;
  bounds_ = {x0, z0, x1, z1};
  b2BodyDef def;
  def.type = b2_staticBody;
  b2Body* body = world_->CreateBody(&def);
  const float h = static_cast<float>(kGridSize / 2);
  // one box per maximal run of blocked cells along x keeps the fixture count low
  auto blocked = [&](int gx, int gz) { return free.count({gz, gx}) == 0; };
  ForEachRunAlongX(x0, z0, x1, z1, blocked, [&](int gx, int end, int gz) {
    b2PolygonShape box;
    const float cx = static_cast<float>((gx + end) * kGridSize / 2);
    const float half = static_cast<float>((end - gx + 1) * kGridSize / 2);
    box.SetAsBox(half, h, b2Vec2(cx, static_cast<float>(gz * kGridSize)), 0.0f);
    b2FixtureDef fd;
    fd.shape = &box;
    fd.filter.categoryBits = kBlockedBits;
    fd.userData.pointer = 0;
    body->CreateFixture(&fd);
    ++num_blocked_;
  });
}

Layout::~Layout() = default;

void Layout::AddOccluder(ObjectHandle h, const Box3& box) {
  b2BodyDef def;
  def.type = b2_staticBody;
  b2Body* body = world_->CreateBody(&def);
  b2PolygonShape shape;
  const float hx = static_cast<float>(std::max(0.01, (box.hi.x - box.lo.x) / 2));
  const float hz = static_cast<float>(std::max(0.01, (box.hi.z - box.lo.z) / 2));
  shape.SetAsBox(
      hx, hz,
      b2Vec2(static_cast<float>((box.lo.x + box.hi.x) / 2), static_cast<float>((box.lo.z + box.hi.z) / 2)),
      0.0f);
  b2FixtureDef fd;
  fd.shape = &shape;
  fd.isSensor = true;
  fd.filter.categoryBits = kOccluderBits;
  occluder_boxes_.push_back(box);
  occluder_handles_.push_back(h);
  fd.userData.pointer = occluder_boxes_.size();
  body->CreateFixture(&fd);
}

bool Layout::IsFree(GridCell cell) const {
  // beyond the blocked margin there is nothing to stand on
  if (cell.gx < bounds_[0] || cell.gz < bounds_[1] || cell.gx > bounds_[2] || cell.gz > bounds_[3])
    return false;
  const b2Vec2 p(static_cast<float>(cell.gx * kGridSize), static_cast<float>(cell.gz * kGridSize));
  b2CircleShape agent;
  agent.m_radius = static_cast<float>(kAgentRadius);
  b2Transform at;
  at.Set(p, 0.0f);

  struct Query : b2QueryCallback {
    const b2CircleShape* agent;
    b2Transform at;
    bool hit = false;
    bool ReportFixture(b2Fixture* f) override {
      if ((f->GetFilterData().categoryBits & kBlockedBits) == 0) return true;
      if (b2TestOverlap(f->GetShape(), 0, agent, 0, f->GetBody()->GetTransform(), at)) {
        hit = true;
        return false;
      }
      return true;
    }
  } q;
  q.agent = &agent;
  q.at = at;
  b2AABB aabb;
  const float r = agent.m_radius;
  aabb.lowerBound = p - b2Vec2(r, r);
  aabb.upperBound = p + b2Vec2(r, r);
  world_->QueryAABB(&q, aabb);
  return !q.hit;
}

ObjectHandle Layout::SegmentBlocked(const Vec3& a, const Vec3& b, double tolerance,
                                    absl::FunctionRef<bool(ObjectHandle)> skip) const {
  const b2Vec2 p1 = Xz(a), p2 = Xz(b);
  if (b2DistanceSquared(p1, p2) < 1e-10f) {
    // vertical segment: test the boxes directly
    for (size_t i = 0; i < occluder_boxes_.size(); ++i) {
      if (!skip(occluder_handles_[i]) && SegmentInsideLength(a, b, occluder_boxes_[i]) > tolerance)
        return occluder_handles_[i];
    }
    return kNoObject;
  }
  struct Cast : b2RayCastCallback {
    const Layout* layout;
    const Vec3* a;
    const Vec3* b;
    double tolerance;
    absl::FunctionRef<bool(ObjectHandle)>* skip;
    ObjectHandle blocked = kNoObject;
    float ReportFixture(b2Fixture* f, const b2Vec2&, const b2Vec2&, float) override {
      const uintptr_t k = f->GetUserData().pointer;
      if (k == 0) return -1.0f;  // blocked cells do not hide anything
      const size_t i = k - 1;
      if ((*skip)(layout->occluder_handles_[i])) return -1.0f;
      if (SegmentInsideLength(*a, *b, layout->occluder_boxes_[i]) <= tolerance) return -1.0f;
      blocked = layout->occluder_handles_[i];
      return 0.0f;
    }
  } cast;
  cast.layout = this;
  cast.a = &a;
  cast.b = &b;
  cast.tolerance = tolerance;
  cast.skip = &skip;
  world_->RayCast(&cast, p1, p2);
  if (cast.blocked != kNoObject) return cast.blocked;
  // Box2D's raycast misses fixtures that contain the start point: test those
  struct Inside : b2QueryCallback {
    const Layout* layout;
    const Vec3* a;
    const Vec3* b;
    double tolerance;
    absl::FunctionRef<bool(ObjectHandle)>* skip;
    ObjectHandle blocked = kNoObject;
    bool ReportFixture(b2Fixture* f) override {
      const uintptr_t k = f->GetUserData().pointer;
      if (k == 0) return true;
      const size_t i = k - 1;
      if ((*skip)(layout->occluder_handles_[i])) return true;
      if (!f->TestPoint(b2Vec2(static_cast<float>(a->x), static_cast<float>(a->z)))) return true;
      if (SegmentInsideLength(*a, *b, layout->occluder_boxes_[i]) <= tolerance) return true;
      blocked = layout->occluder_handles_[i];
      return false;
    }
  } inside;
  inside.layout = this;
  inside.a = &a;
  inside.b = &b;
  inside.tolerance = tolerance;
  inside.skip = &skip;
  b2AABB aabb;
  aabb.lowerBound = p1 - b2Vec2(0.001f, 0.001f);
  aabb.upperBound = p1 + b2Vec2(0.001f, 0.001f);
  world_->QueryAABB(&inside, aabb);
  return inside.blocked;
}

}  // namespace embert::sim
