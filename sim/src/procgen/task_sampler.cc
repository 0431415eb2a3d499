// The task sampler: feasible ALFRED tasks for a layout, bound to instances.
#include "embert/sim/procgen/task_sampler.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "geometry.h"

namespace embert::sim::procgen {
namespace {

using C = ObjectClass;

bool Has(const std::vector<ObjectClass>& v, ObjectClass c) {
  return std::find(v.begin(), v.end(), c) != v.end();
}

// the furniture classes of a layout (receptacles and fixtures), sorted and unique
std::vector<ObjectClass> FurnitureClasses(const SceneSpec& layout) {
  std::vector<ObjectClass> out;
  for (const ObjectSpec& o : layout.objects) {
    if (!Has(out, o.cls)) out.push_back(o.cls);
  }
  std::sort(out.begin(), out.end());
  return out;
}

const std::vector<ObjectClass>& OpenableReceptacles() {
  static const std::vector<ObjectClass> k = {C::kFridge,    C::kCabinet, C::kDrawer,
                                             C::kMicrowave, C::kToilet,  C::kSafe};
  return k;
}

// true if some receptacle of the layout outside `avoid` may hold a spawned `cls`
bool Spawnable(ObjectClass cls, const std::vector<ObjectClass>& furniture,
               const std::vector<ObjectClass>& avoid) {
  for (ObjectClass r : furniture) {
    if (IsSpawnReceptacle(r) && CanContain(r, cls) && !Has(avoid, r)) return true;
  }
  return false;
}

struct Candidate {
  TaskSpec task;
  ObjectClass knife = C::kNone;
};

std::vector<ObjectClass> AvoidFor(const TaskSpec& t) {
  std::vector<ObjectClass> avoid = {t.parent};
  // a whole to slice and a movable receptacle must start in the open
  if (t.sliced || t.type == TaskType::kPickAndPlaceWithMovableRecep) {
    for (ObjectClass c : OpenableReceptacles()) avoid.push_back(c);
  }
  if (t.type == TaskType::kPickCleanThenPlaceInRecep) avoid.push_back(C::kSinkBasin);
  return avoid;
}

std::vector<Candidate> Enumerate(TaskType type, RoomKind kind, const std::vector<ObjectClass>& furniture) {
  std::vector<Candidate> out;
  const std::vector<ObjectClass>& pool = PickupableClasses(kind);
  std::vector<ObjectClass> parents;
  for (ObjectClass r : furniture) {
    if (HasFlags(r, kReceptacle)) parents.push_back(r);
  }
  const bool has_knife = Has(pool, C::kKnife) || Has(pool, C::kButterKnife);
  for (ObjectClass obj : pool) {
    for (int sliced = 0; sliced < 2; ++sliced) {
      if (sliced && (!has_knife || SliceClassOf(obj) == C::kNone || type == TaskType::kPickTwoObjAndPlace ||
                     type == TaskType::kLookAtObjInLight)) {
        continue;
      }
      TaskSpec t;
      t.type = type;
      t.object = obj;
      t.sliced = sliced != 0;
      const ObjectClass goal = t.target_class();
      if (type == TaskType::kLookAtObjInLight) {
        for (ObjectClass lamp : {C::kDeskLamp, C::kFloorLamp}) {
          if (!Has(furniture, lamp)) continue;
          t.toggle = lamp;
          if (Spawnable(obj, furniture, {})) out.push_back({t, C::kNone});
        }
        continue;
      }
      ObjectClass appliance = C::kNone;
      if (type == TaskType::kPickCleanThenPlaceInRecep) appliance = C::kSinkBasin;
      if (type == TaskType::kPickHeatThenPlaceInRecep) appliance = C::kMicrowave;
      if (type == TaskType::kPickCoolThenPlaceInRecep) appliance = C::kFridge;
      if (appliance != C::kNone) {
        if (!Has(furniture, appliance) || !CanContain(appliance, goal)) continue;
        if (appliance == C::kSinkBasin && !Has(furniture, C::kFaucet)) continue;
        const uint32_t need = type == TaskType::kPickCleanThenPlaceInRecep  ? kCleanable
                              : type == TaskType::kPickHeatThenPlaceInRecep ? kHeatable
                                                                            : kCoolable;
        if (!HasFlags(goal, need)) continue;
      }
      for (ObjectClass parent : parents) {
        if (parent == appliance) continue;
        t.parent = parent;
        std::vector<ObjectClass> mreceps = {C::kNone};
        if (type == TaskType::kPickAndPlaceWithMovableRecep) {
          mreceps.clear();
          for (ObjectClass m : pool) {
            if (HasFlags(m, kMovableReceptacle) && m != obj && CanContain(m, goal) && CanContain(parent, m)) {
              mreceps.push_back(m);
            }
          }
        } else if (!CanContain(parent, goal)) {
          continue;
        }
        for (ObjectClass m : mreceps) {
          t.mrecep = m;
          const std::vector<ObjectClass> avoid = AvoidFor(t);
          if (!Spawnable(obj, furniture, avoid)) continue;
          if (m != C::kNone && !Spawnable(m, furniture, avoid)) continue;
          if (t.sliced) {
            for (ObjectClass knife : {C::kKnife, C::kButterKnife}) {
              if (Has(pool, knife) && Spawnable(knife, furniture, {}) && CanContain(parent, knife)) {
                out.push_back({t, knife});
              }
            }
          } else {
            out.push_back({t, C::kNone});
          }
        }
      }
    }
  }
  return out;
}

double Dist2(const ObjectSpec& a, const ObjectSpec& b) {
  const double dx = a.center.x - b.center.x, dz = a.center.z - b.center.z;
  return dx * dx + dz * dz;
}

// the ids of the objects of class `cls` that do not start in a receptacle of class `avoid`
std::vector<const ObjectSpec*> Instances(const SceneSpec& s, ObjectClass cls, ObjectClass avoid) {
  std::vector<const ObjectSpec*> out;
  for (const ObjectSpec& o : s.objects) {
    if (o.cls != cls) continue;
    bool bad = false;
    for (const ObjectSpec* p = &o; p != nullptr && !p->parent_id.empty();) {
      const ObjectSpec* up = nullptr;
      for (const ObjectSpec& q : s.objects) {
        if (q.id == p->parent_id) up = &q;
      }
      if (up != nullptr && up->cls == avoid) bad = true;
      p = up;
    }
    if (!bad) out.push_back(&o);
  }
  return out;
}

}  // namespace

std::vector<RoomKind> RoomKindsFor(TaskType type) {
  switch (type) {
    case TaskType::kLookAtObjInLight:
      return {RoomKind::kLivingRoom, RoomKind::kBedroom};
    case TaskType::kPickCleanThenPlaceInRecep:
      return {RoomKind::kKitchen, RoomKind::kBathroom};
    case TaskType::kPickHeatThenPlaceInRecep:
    case TaskType::kPickCoolThenPlaceInRecep:
      return {RoomKind::kKitchen};
    case TaskType::kPickAndPlaceWithMovableRecep:
      return {RoomKind::kKitchen, RoomKind::kLivingRoom, RoomKind::kBedroom};
    default:
      return {RoomKind::kKitchen, RoomKind::kLivingRoom, RoomKind::kBedroom, RoomKind::kBathroom};
  }
}

absl::StatusOr<SampledTask> SampleTask(TaskType type, const LayoutId& layout_id, const SceneSpec& layout,
                                       uint64_t seed) {
  const std::vector<Candidate> all = Enumerate(type, layout_id.kind, FurnitureClasses(layout));
  if (all.empty()) {
    return absl::FailedPreconditionError(
        absl::StrCat(LayoutName(layout_id), " cannot host a ", TaskTypeName(type), " task"));
  }
  Rng rng(MixSeed(seed, 0x7461736bull));
  // sliced variants are a third of the tasks that have them
  std::vector<Candidate> sliced, whole;
  for (const Candidate& c : all) (c.task.sliced ? sliced : whole).push_back(c);
  const Candidate& c =
      (!sliced.empty() && (whole.empty() || rng.Chance(0.35))) ? rng.Pick(sliced) : rng.Pick(whole);
  SampledTask out;
  out.task = c.task;
  out.request.layout = layout_id;
  out.request.seed = MixSeed(seed, 0x7363656e65ull);
  out.request.required = {c.task.object};
  if (type == TaskType::kPickTwoObjAndPlace) out.request.required.push_back(c.task.object);
  if (c.task.mrecep != C::kNone) out.request.required.push_back(c.task.mrecep);
  if (c.knife != C::kNone) out.request.required.push_back(c.knife);
  out.request.avoid_parents = AvoidFor(c.task);
  if (type == TaskType::kPickCleanThenPlaceInRecep) out.request.dirty = {c.task.object};
  return out;
}

absl::StatusOr<TaskBindings> BindTask(const TaskSpec& task, const SceneSpec& scene, uint64_t seed) {
  Rng rng(MixSeed(seed, 0x62696e64ull));
  TaskBindings b;
  auto missing = [&](const char* what, ObjectClass cls) {
    return absl::FailedPreconditionError(
        absl::StrCat(scene.name, " has no usable ", what, " ", ClassName(cls)));
  };
  std::vector<const ObjectSpec*> objs = Instances(scene, task.object, task.parent);
  if (task.sliced || task.type == TaskType::kPickAndPlaceWithMovableRecep) {
    // only wholes in the open: slicing and carrying need them visible
    std::vector<const ObjectSpec*> open;
    for (const ObjectSpec* o : objs) {
      bool enclosed = false;
      for (const ObjectSpec& p : scene.objects)
        enclosed |= p.id == o->parent_id && HasFlags(p.cls, kOpenable);
      if (!enclosed) open.push_back(o);
    }
    objs = open;
  }
  const size_t need = task.type == TaskType::kPickTwoObjAndPlace ? 2 : 1;
  if (objs.size() < need) return missing("object", task.object);
  rng.Shuffle(&objs);
  for (size_t i = 0; i < need; ++i) b.objects.push_back(objs[i]->id);
  const ObjectSpec& first = *objs[0];
  auto nearest = [&](const std::vector<const ObjectSpec*>& v, const ObjectSpec& to) {
    const ObjectSpec* best = v[0];
    for (const ObjectSpec* o : v) {
      if (Dist2(*o, to) < Dist2(*best, to)) best = o;
    }
    return best->id;
  };
  if (task.type != TaskType::kLookAtObjInLight) {
    const std::vector<const ObjectSpec*> parents = Instances(scene, task.parent, C::kNone);
    if (parents.empty()) return missing("receptacle", task.parent);
    b.parent = rng.Pick(parents)->id;
  } else {
    const std::vector<const ObjectSpec*> lamps = Instances(scene, task.toggle, C::kNone);
    if (lamps.empty()) return missing("lamp", task.toggle);
    b.toggle = nearest(lamps, first);
  }
  if (task.type == TaskType::kPickAndPlaceWithMovableRecep) {
    std::vector<const ObjectSpec*> m;
    for (const ObjectSpec* o : Instances(scene, task.mrecep, task.parent)) {
      bool used = false;
      for (const ObjectSpec& c : scene.objects) used |= c.parent_id == o->id;
      if (!used) m.push_back(o);
    }
    if (m.empty()) return missing("movable receptacle", task.mrecep);
    b.mrecep = nearest(m, first);
  }
  const ObjectClass appliance = task.type == TaskType::kPickCleanThenPlaceInRecep  ? C::kSinkBasin
                                : task.type == TaskType::kPickHeatThenPlaceInRecep ? C::kMicrowave
                                : task.type == TaskType::kPickCoolThenPlaceInRecep ? C::kFridge
                                                                                   : C::kNone;
  if (appliance != C::kNone) {
    const std::vector<const ObjectSpec*> a = Instances(scene, appliance, C::kNone);
    if (a.empty()) return missing("appliance", appliance);
    b.appliance = nearest(a, first);
    if (appliance == C::kSinkBasin) {
      // the faucet the World pairs with this basin: the nearest one
      const ObjectSpec* basin = nullptr;
      for (const ObjectSpec& o : scene.objects) {
        if (o.id == b.appliance) basin = &o;
      }
      const std::vector<const ObjectSpec*> f = Instances(scene, C::kFaucet, C::kNone);
      if (f.empty() || basin == nullptr) return missing("faucet", C::kFaucet);
      b.faucet = nearest(f, *basin);
    }
  }
  if (task.sliced) {
    std::vector<const ObjectSpec*> knives = Instances(scene, C::kKnife, C::kNone);
    for (const ObjectSpec* k : Instances(scene, C::kButterKnife, C::kNone)) knives.push_back(k);
    if (knives.empty()) return missing("knife", C::kKnife);
    b.knife = nearest(knives, first);
  }
  return b;
}

}  // namespace embert::sim::procgen
