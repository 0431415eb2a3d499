// World construction, queries, bookkeeping and dynamics coupling.
#include "embert/sim/world.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "embert/sim/layout.h"

namespace embert::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

double Dist(const Vec3& a, const Vec3& b) {
  const double dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

// camera basis at (yaw, horizon): forward, right, up
struct Basis {
  Vec3 f, r, u;
};

Basis CameraBasis(int yaw, int horizon) {
  const double t = yaw * kPi / 180.0, p = horizon * kPi / 180.0;
  const double st = std::sin(t), ct = std::cos(t), sp = std::sin(p), cp = std::cos(p);
  return {{st * cp, -sp, ct * cp}, {ct, 0.0, -st}, {st * sp, cp, ct * sp}};
}

double Dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

// false only if all 8 corners lie outside one plane of the 90° frustum
bool BoxInFrustum(const Box3& box, const Vec3& cam, const Basis& b) {
  if (box.Contains(cam)) return true;
  int out[5] = {0, 0, 0, 0, 0};
  for (int i = 0; i < 8; ++i) {
    const Vec3 p{(i & 1) ? box.hi.x : box.lo.x, (i & 2) ? box.hi.y : box.lo.y, (i & 4) ? box.hi.z : box.lo.z};
    const Vec3 rel{p.x - cam.x, p.y - cam.y, p.z - cam.z};
    const double zc = Dot(rel, b.f), xc = Dot(rel, b.r), yc = Dot(rel, b.u);
    out[0] += zc <= 1e-6;
    out[1] += xc > zc;
    out[2] += -xc > zc;
    out[3] += yc > zc;
    out[4] += -yc > zc;
  }
  for (int k : out) {
    if (k == 8) return false;
  }
  return true;
}

template <typename T>
void HashBytes(uint64_t* h, const T& v) {
  unsigned char bytes[sizeof(T)];
  std::memcpy(bytes, &v, sizeof(T));
  for (unsigned char c : bytes) {
    *h ^= c;
    *h *= 1099511628211ull;
  }
}

}  // namespace

World::World() = default;
World::~World() = default;

absl::StatusOr<std::unique_ptr<World>> World::Create(const SceneSpec& spec) {
  if (absl::Status s = spec.Validate(); !s.ok()) return s;
  std::unique_ptr<World> w(new World());
  if (absl::Status s = w->Build(spec); !s.ok()) return s;
  return w;
}

absl::Status World::Build(const SceneSpec& spec) {
  name_ = spec.name;
  agent_ = spec.agent;
  camera_height_ = spec.camera_height;
  room_temperature_ = spec.room_temperature;
  dynamics_params_.room_temperature = spec.room_temperature;
  objects_.reserve(spec.objects.size() + 16);
  for (const ObjectSpec& s : spec.objects) {
    Object o;
    o.cls = s.cls;
    o.id = s.id;
    o.center = s.center;
    const ObjectClassInfo& info = ClassInfo(s.cls);
    o.extents = (s.extents.x > 0 || s.extents.y > 0 || s.extents.z > 0)
                    ? s.extents
                    : Vec3{info.extents[0], info.extents[1], info.extents[2]};
    o.yaw = s.yaw;
    o.open = s.open;
    o.toggled = s.toggled;
    o.temperature = spec.room_temperature;
    o.dirt = (s.dirty && HasFlags(s.cls, kCleanable)) ? 1.0 : 0.0;
    AddObject(std::move(o));
  }
  for (size_t i = 0; i < spec.objects.size(); ++i) {
    if (!spec.objects[i].parent_id.empty()) {
      Attach(static_cast<ObjectHandle>(i + 1), FindById(spec.objects[i].parent_id));
    }
  }
  layout_ = std::make_unique<Layout>(spec.reachable);
  for (const Object& o : objects_) {
    // furniture and structures hide things; small fixtures (faucets, knobs, lamps) do not
    if (!o.Is(kPickupable) && (o.Is(kReceptacle) || o.Is(kStructure))) {
      layout_->AddOccluder(o.handle, Box3::FromCenter(o.center, o.extents));
    }
  }
  // each sink basin drains under its nearest faucet (as ALFRED pairs them)
  for (const Object& basin : objects_) {
    if (basin.cls != ObjectClass::kSinkBasin) continue;
    ObjectHandle best = kNoObject;
    double best_d = 1e9;
    for (const Object& f : objects_) {
      if (f.cls != ObjectClass::kFaucet) continue;
      const double d = Dist(f.center, basin.center);
      if (d < best_d) best = f.handle, best_d = d;
    }
    if (best != kNoObject) sink_faucet_[basin.handle] = best;
  }
  return ResetDynamics();
}

ObjectHandle World::AddObject(Object o) {
  o.handle = static_cast<ObjectHandle>(objects_.size() + 1);
  by_id_[o.id] = o.handle;
  objects_.push_back(std::move(o));
  return objects_.back().handle;
}

const Object* World::Get(ObjectHandle h) const {
  if (h == kNoObject || h > objects_.size()) return nullptr;
  return &objects_[h - 1];
}

Object* World::GetMutable(ObjectHandle h) {
  if (h == kNoObject || h > objects_.size()) return nullptr;
  return &objects_[h - 1];
}

ObjectHandle World::FindById(absl::string_view id) const {
  auto it = by_id_.find(std::string(id.data(), id.size()));
  return it == by_id_.end() ? kNoObject : it->second;
}

Vec3 World::CameraPosition() const { return CameraAt(agent_.cell); }

bool World::IsFree(GridCell cell) const { return layout_->IsFree(cell); }

bool World::IsEnclosed(ObjectHandle h) const {
  const Object* o = Get(h);
  for (int guard = 0; o != nullptr && o->parent != kNoObject && guard < 64; ++guard) {
    o = Get(o->parent);
    if (o != nullptr && o->Is(kOpenable) && !o->open) return true;
  }
  return false;
}

bool World::IsInside(ObjectHandle h, ObjectHandle ancestor) const {
  const Object* o = Get(h);
  for (int guard = 0; o != nullptr && guard < 64; ++guard) {
    if (o->handle == ancestor) return true;
    o = Get(o->parent);
  }
  return false;
}

Vec3 World::CameraAt(GridCell cell) const {
  return {cell.gx * kGridSize, camera_height_, cell.gz * kGridSize};
}

bool World::InFieldOfView(const AgentPose& pose, ObjectHandle h) const {
  const Object* o = Get(h);
  if (o == nullptr) return false;
  return BoxInFrustum(Box3::FromCenter(o->center, o->extents), CameraAt(pose.cell),
                      CameraBasis(pose.yaw, pose.horizon));
}

World::Sight World::SightFrom(const AgentPose& pose, ObjectHandle h, SightQuery query) const {
  Sight s;
  const Object* o = Get(h);
  if (o == nullptr || o->removed) return s.kind = Sight::kGone, s;
  if (o->held) return s.kind = Sight::kHeld, s;
  if (!query.ignore_enclosure && IsEnclosed(h)) return s.kind = Sight::kEnclosed, s;
  const Vec3 cam = CameraAt(pose.cell);
  const Box3 box = Box3::FromCenter(o->center, o->extents);
  const Vec3 nearest = box.Clamp(cam);
  // THOR measures reach from the agent's vertical axis (a capsule), so horizontally
  s.distance = std::hypot(nearest.x - cam.x, nearest.z - cam.z);
  if (s.distance > kVisibilityDistance) return s.kind = Sight::kTooFar, s;
  if (query.check_view && !BoxInFrustum(box, cam, CameraBasis(pose.yaw, pose.horizon)))
    return s.kind = Sight::kOutsideView, s;
  // an occluder may not be the target, hold it, sit on it, surround the camera
  // or be a receptacle whose footprint holds the target (it rests on or in it)
  auto skip = [&](ObjectHandle k) {
    if (IsInside(h, k) || IsInside(k, h)) return true;
    const Object* occ = Get(k);
    if (occ == nullptr || (occ->Is(kOpenable) && occ->open)) return true;  // an open door hides nothing
    const Box3 ob = Box3::FromCenter(occ->center, occ->extents);
    if (ob.Contains(cam)) return true;
    const bool over = o->center.x >= ob.lo.x - 0.05 && o->center.x <= ob.hi.x + 0.05 &&
                      o->center.z >= ob.lo.z - 0.05 && o->center.z <= ob.hi.z + 0.05;
    if (over && occ->Is(kReceptacle) && o->Is(kPickupable)) return true;
    // furniture the target is part of (a drawer in a dresser) or tucked under (a counter slab)
    return ob.Contains(o->center) || (over && ob.lo.y >= box.hi.y - 0.05);
  };
  // visible if its top, centre, nearest point or the middle of its facing side can be seen
  const Vec3 targets[4] = {
      {o->center.x, box.hi.y, o->center.z}, o->center, nearest, {nearest.x, o->center.y, nearest.z}};
  for (const Vec3& t : targets) {
    s.blocker = layout_->SegmentBlocked(cam, t, 0.05, skip);
    if (s.blocker == kNoObject) return s;
  }
  s.kind = Sight::kBlocked;
  return s;
}

std::string World::WhyNotVisible(ObjectHandle h) const {
  const Sight s = SightFrom(agent_, h, SightQuery{});
  switch (s.kind) {
    case Sight::kVisible:
      return "";
    case Sight::kGone:
      return "no such object";
    case Sight::kHeld:
      return "it is in hand";
    case Sight::kEnclosed:
      return "inside a closed receptacle";
    case Sight::kTooFar:
      return absl::StrFormat("too far (%.2f m > 1.5 m)", s.distance);
    case Sight::kOutsideView:
      return "outside the field of view";
    case Sight::kBlocked:
      return absl::StrCat("line of sight blocked by ", Get(s.blocker)->id);
  }
  return "";
}

bool World::IsVisible(ObjectHandle h) const { return WhyNotVisible(h).empty(); }

std::vector<ObjectHandle> World::VisibleObjects() const {
  std::vector<ObjectHandle> out;
  for (const Object& o : objects_) {
    if (IsVisible(o.handle)) out.push_back(o.handle);
  }
  return out;
}

void World::Detach(ObjectHandle h) {
  Object* o = GetMutable(h);
  if (o == nullptr || o->parent == kNoObject) return;
  Object* p = GetMutable(o->parent);
  if (p != nullptr) {
    auto& c = p->contents;
    c.erase(std::remove(c.begin(), c.end(), h), c.end());
  }
  o->parent = kNoObject;
}

void World::Attach(ObjectHandle h, ObjectHandle parent) {
  Detach(h);
  Object* o = GetMutable(h);
  Object* p = GetMutable(parent);
  if (o == nullptr || p == nullptr) return;
  o->parent = parent;
  p->contents.push_back(h);
}

void World::MoveTree(ObjectHandle h, const Vec3& delta) {
  Object* o = GetMutable(h);
  if (o == nullptr) return;
  o->center.x += delta.x;
  o->center.y += delta.y;
  o->center.z += delta.z;
  for (ObjectHandle c : o->contents) MoveTree(c, delta);
}

void World::PlaceHeld() {
  Object* o = GetMutable(held_);
  if (o == nullptr) return;
  // in front of the camera, below the line of sight
  const double t = agent_.yaw * kPi / 180.0;
  const Vec3 cam = CameraPosition();
  const Vec3 want{cam.x + 0.4 * std::sin(t), cam.y - 0.35, cam.z + 0.4 * std::cos(t)};
  MoveTree(held_, {want.x - o->center.x, want.y - o->center.y, want.z - o->center.z});
}

int World::Capacity(ObjectHandle receptacle) const {
  const Object* r = Get(receptacle);
  if (r == nullptr) return 0;
  // one item per 50 cm^2 of footprint, at least three (a cup of spoons), at most 64
  const double area = r->extents.x * r->extents.z;
  return std::clamp(static_cast<int>(area / 0.005), 3, 64);
}

absl::Status World::ResetDynamics() {
  body_objects_.clear();
  std::vector<ThermalBody> bodies;
  for (const Object& o : objects_) {
    if (o.removed || !o.Is(kPickupable)) continue;
    if (!(o.Is(kHeatable) || o.Is(kCoolable) || o.Is(kCleanable))) continue;
    body_objects_.push_back(o.handle);
    bodies.push_back({o.temperature, o.dirt, o.heated, o.cooled, o.clean});
  }
  env_.resize(bodies.size());
  auto d = Dynamics::Create(bodies, time_, dynamics_params_);
  if (!d.ok()) return d.status();
  dynamics_ = std::move(*d);
  return absl::OkStatus();
}

absl::Status World::AdvanceTime(double seconds) {
  const DynamicsParams& p = dynamics_params_;
  for (size_t i = 0; i < body_objects_.size(); ++i) {
    Environment e{p.room_temperature, p.room_rate, 0.0};
    const Object* o = Get(body_objects_[i]);
    // the innermost appliance around the body sets its temperature
    for (const Object* a = Get(o->parent); a != nullptr; a = Get(a->parent)) {
      if (a->cls == ObjectClass::kMicrowave) {
        if (!a->open && a->toggled) e = {p.microwave_temperature, p.microwave_rate, e.wash_rate};
        break;
      }
      if (a->cls == ObjectClass::kFridge) {
        if (!a->open) e = {p.fridge_temperature, p.fridge_rate, e.wash_rate};
        break;
      }
    }
    for (const Object* a = Get(o->parent); a != nullptr; a = Get(a->parent)) {
      if (a->cls != ObjectClass::kSinkBasin) continue;
      auto f = sink_faucet_.find(a->handle);
      if (f != sink_faucet_.end() && Get(f->second)->toggled) e.wash_rate = p.wash_rate;
      break;
    }
    env_[i] = e;
  }
  events_.clear();
  absl::Status s = dynamics_->Advance(seconds, env_, &events_);
  time_ += seconds;
  SyncBodies();
  return s;
}

void World::SyncBodies() {
  for (size_t i = 0; i < body_objects_.size(); ++i) {
    Object* o = GetMutable(body_objects_[i]);
    const ThermalBody& b = dynamics_->body(static_cast<int>(i));
    o->temperature = b.temperature;
    o->dirt = b.dirt;
    o->heated = o->Is(kHeatable) && (o->heated || b.heated);
    o->cooled = o->Is(kCoolable) && (o->cooled || b.cooled);
    o->clean = o->Is(kCleanable) && (o->clean || b.clean);
  }
}

uint64_t World::Hash() const {
  uint64_t h = 1469598103934665603ull;
  HashBytes(&h, agent_.cell.gx);
  HashBytes(&h, agent_.cell.gz);
  HashBytes(&h, agent_.yaw);
  HashBytes(&h, agent_.horizon);
  HashBytes(&h, held_);
  HashBytes(&h, time_);
  for (const Object& o : objects_) {
    HashBytes(&h, o.handle);
    HashBytes(&h, o.cls);
    HashBytes(&h, o.center.x);
    HashBytes(&h, o.center.y);
    HashBytes(&h, o.center.z);
    HashBytes(&h, o.parent);
    const uint32_t flags = (o.removed << 0) | (o.held << 1) | (o.open << 2) | (o.toggled << 3) |
                           (o.sliced << 4) | (o.heated << 5) | (o.cooled << 6) | (o.clean << 7);
    HashBytes(&h, flags);
    HashBytes(&h, o.temperature);
    HashBytes(&h, o.dirt);
    for (ObjectHandle c : o.contents) HashBytes(&h, c);
  }
  return h;
}

}  // namespace embert::sim
