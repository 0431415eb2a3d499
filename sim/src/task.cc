// ALFRED goal conditions and metrics.
#include "embert/sim/task.h"

#include <algorithm>
#include <string>

#include "absl/strings/str_cat.h"

namespace embert::sim {
namespace {

constexpr const char* kTaskNames[kNumTaskTypes] = {"pick_and_place_simple",
                                                   "pick_two_obj_and_place",
                                                   "look_at_obj_in_light",
                                                   "pick_clean_then_place_in_recep",
                                                   "pick_heat_then_place_in_recep",
                                                   "pick_cool_then_place_in_recep",
                                                   "pick_and_place_with_movable_recep"};

std::vector<const Object*> OfClass(const World& w, ObjectClass c) {
  std::vector<const Object*> out;
  for (const Object& o : w.objects()) {
    if (!o.removed && o.cls == c) out.push_back(&o);
  }
  return out;
}

// objects of class `c` lying (transitively) in or on some receptacle of class `r`
std::vector<const Object*> InReceptacleOf(const World& w, ObjectClass c, ObjectClass r) {
  std::vector<const Object*> out;
  for (const Object* o : OfClass(w, c)) {
    if (o->held) continue;
    for (const Object* p = w.Get(o->parent); p != nullptr; p = w.Get(p->parent)) {
      if (p->cls == r) {
        out.push_back(o);
        break;
      }
    }
  }
  return out;
}

}  // namespace

const char* TaskTypeName(TaskType t) {
  const int i = static_cast<int>(t);
  return (i >= 0 && i < kNumTaskTypes) ? kTaskNames[i] : "";
}

absl::StatusOr<TaskType> TaskTypeFromName(absl::string_view name) {
  for (int i = 0; i < kNumTaskTypes; ++i) {
    if (name == kTaskNames[i]) return static_cast<TaskType>(i);
  }
  return absl::NotFoundError(
      absl::StrCat("unknown task_type \"", std::string(name.data(), name.size()), "\""));
}

ObjectClass TaskSpec::target_class() const { return sliced ? SliceClassOf(object) : object; }

absl::Status TaskSpec::Validate() const {
  if (object == ObjectClass::kNone) return absl::InvalidArgumentError("task.object is not set");
  if (sliced && SliceClassOf(object) == ObjectClass::kNone) {
    return absl::InvalidArgumentError(
        absl::StrCat("task.sliced is set but ", ClassName(object), " is not sliceable"));
  }
  if (type == TaskType::kLookAtObjInLight) {
    if (!HasFlags(toggle, kToggleable)) {
      return absl::InvalidArgumentError("task.toggle must be a toggleable class");
    }
    return absl::OkStatus();
  }
  if (!HasFlags(parent, kReceptacle)) {
    return absl::InvalidArgumentError("task.parent must be a receptacle class");
  }
  if (type == TaskType::kPickAndPlaceWithMovableRecep && !HasFlags(mrecep, kMovableReceptacle)) {
    return absl::InvalidArgumentError("task.mrecep must be a movable receptacle class");
  }
  return absl::OkStatus();
}

GoalStatus EvaluateGoal(const TaskSpec& task, const World& world) {
  GoalStatus g;
  const ObjectClass target = task.target_class();
  int met = 0, total = 0;
  if (task.sliced) {
    // some piece of the target class exists
    total += 1;
    met += !OfClass(world, target).empty();
  }
  switch (task.type) {
    case TaskType::kPickAndPlaceSimple: {
      total += 1;
      met += !InReceptacleOf(world, target, task.parent).empty();
      break;
    }
    case TaskType::kPickTwoObjAndPlace: {
      // the most objects of the class in any single receptacle, up to 2
      total += 2;
      int best = 0;
      for (const Object* r : OfClass(world, task.parent)) {
        int n = 0;
        for (const Object* o : OfClass(world, target))
          n += !o->held && world.IsInside(o->handle, r->handle) && o != r;
        best = std::max(best, n);
      }
      met += std::min(best, 2);
      break;
    }
    case TaskType::kLookAtObjInLight: {
      total += 2;
      bool lit = false;
      for (const Object* t : OfClass(world, task.toggle)) lit |= t->toggled && world.IsVisible(t->handle);
      met += lit;
      const Object* held = world.Get(world.held());
      met += held != nullptr && held->cls == target;
      break;
    }
    case TaskType::kPickCleanThenPlaceInRecep:
    case TaskType::kPickHeatThenPlaceInRecep:
    case TaskType::kPickCoolThenPlaceInRecep: {
      total += 3;
      auto done = [&](const Object* o) {
        if (task.type == TaskType::kPickCleanThenPlaceInRecep) return o->clean;
        if (task.type == TaskType::kPickHeatThenPlaceInRecep) return o->heated;
        return o->cooled;
      };
      const auto placed = InReceptacleOf(world, target, task.parent);
      bool any_done = false, placed_done = false;
      for (const Object* o : OfClass(world, target)) any_done |= done(o);
      for (const Object* o : placed) placed_done |= done(o);
      met += !placed.empty();
      met += any_done;
      met += placed_done;
      break;
    }
    case TaskType::kPickAndPlaceWithMovableRecep: {
      total += 3;
      const auto in_mrecep = InReceptacleOf(world, target, task.mrecep);
      const auto mrecep_placed = InReceptacleOf(world, task.mrecep, task.parent);
      bool both = false;
      for (const Object* o : in_mrecep) {
        for (const Object* m : mrecep_placed) both |= world.IsInside(o->handle, m->handle);
      }
      met += !in_mrecep.empty();
      met += !mrecep_placed.empty();
      met += both;
      break;
    }
  }
  g.met = met;
  g.total = total;
  return g;
}

AggregateMetrics Aggregate(const std::vector<EpisodeMetrics>& episodes) {
  AggregateMetrics a;
  a.episodes = static_cast<int>(episodes.size());
  if (episodes.empty()) return a;
  double s = 0, met = 0, total = 0, plw_s = 0, plw_g = 0, lsum = 0;
  for (const EpisodeMetrics& e : episodes) {
    const double L = e.expert_length;
    const double t = std::max(e.path_length, 1);
    const double w = std::min(1.0, L / t) * L;
    s += e.success;
    met += e.goal_met;
    total += e.goal_total;
    plw_s += e.success * w;
    plw_g += (e.goal_total > 0 ? static_cast<double>(e.goal_met) / e.goal_total : 0.0) * w;
    lsum += L;
  }
  a.success_rate = s / a.episodes;
  a.gc_rate = total > 0 ? met / total : 0.0;
  a.plw_sr = lsum > 0 ? plw_s / lsum : 0.0;
  a.plw_gc = lsum > 0 ? plw_g / lsum : 0.0;
  return a;
}

}  // namespace embert::sim
