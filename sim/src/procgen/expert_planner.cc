// The procedural expert: ALFRED's interaction recipes played in a World.
#include "embert/sim/procgen/expert_planner.h"

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "embert/sim/procgen/navigation.h"
#include "embert/sim/world.h"

namespace embert::sim::procgen {
namespace {

constexpr const char* kSubgoalNames[] = {"GotoLocation", "PickupObject", "PutObject",
                                         "HeatObject",   "CoolObject",   "CleanObject",
                                         "SliceObject",  "ToggleObject", "NoOp"};
constexpr int kMaxLowActions = 900;  // ALFRED's episodes end at 1000 steps

class Expert {
 public:
  Expert(World* world, const SceneSpec& scene) : w_(*world), nav_(*world, scene.reachable) {}

  absl::Status Run(const TaskSpec& task, const TaskBindings& b);
  ExpertPlan& plan() { return plan_; }

 private:
  ObjectHandle H(const std::string& id) const { return w_.FindById(id); }
  const Object& O(ObjectHandle h) const { return *w_.Get(h); }

  void Begin(SubgoalType type, std::vector<ObjectClass> args, const std::string& object_id,
             const std::string& receptacle_id, const std::string& place_id) {
    Subgoal s;
    s.type = type;
    s.args = std::move(args);
    s.object_id = object_id;
    s.receptacle_id = receptacle_id;
    s.place_id = place_id;
    s.start = w_.agent();
    plan_.high.push_back(std::move(s));
  }
  void End() { plan_.high.back().end = w_.agent(); }

  absl::Status Act(ActionType type, ObjectHandle target);
  absl::Status See(const std::vector<ObjectHandle>& targets, bool ignore_enclosure);
  absl::Status Interact(ActionType type, ObjectHandle target) {
    if (absl::Status s = See({target}, false); !s.ok()) return s;
    return Act(type, target);
  }
  // the furniture an object stands on (its outermost receptacle), for language
  ObjectHandle PlaceOf(ObjectHandle h) const {
    const Object* o = w_.Get(h);
    for (int guard = 0; o != nullptr && o->parent != kNoObject && guard < 64; ++guard) o = w_.Get(o->parent);
    return o == nullptr ? h : o->handle;
  }
  ObjectHandle ClosedParent(ObjectHandle h) const {
    const Object* p = w_.Get(O(h).parent);
    return (p != nullptr && p->Is(kOpenable) && !p->open) ? p->handle : kNoObject;
  }

  absl::Status Goto(const std::vector<ObjectHandle>& targets, bool ignore_enclosure, ObjectHandle place);
  absl::Status GotoAndPickup(ObjectHandle o);
  absl::Status Pickup(ObjectHandle o);
  absl::Status Put(ObjectHandle r);
  absl::Status Heat(ObjectHandle o, ObjectHandle m);
  absl::Status Cool(ObjectHandle o, ObjectHandle f);
  absl::Status Clean(ObjectHandle o, ObjectHandle basin, ObjectHandle faucet);
  absl::StatusOr<ObjectHandle> SliceAndTakePiece(ObjectHandle whole, ObjectHandle knife);

  World& w_;
  Navigator nav_;
  ExpertPlan plan_;
};

absl::Status Expert::Act(ActionType type, ObjectHandle target) {
  if (static_cast<int>(plan_.low.size()) >= kMaxLowActions) {
    return absl::FailedPreconditionError(
        absl::StrCat("the expert needs more than ", kMaxLowActions, " steps"));
  }
  LowAction low;
  low.type = type;
  low.high_idx = static_cast<int>(plan_.high.size()) - 1;
  if (IsInteraction(type)) {
    low.object_id = O(target).id;
    if (type == ActionType::kPutObject && w_.held() != kNoObject) low.held_id = O(w_.held()).id;
  }
  Action a;
  a.type = type;
  a.object = target;
  const ActionResult r = w_.Act(a);
  if (!r.success) {
    return absl::FailedPreconditionError(absl::StrCat("step ", plan_.low.size(), " ", ActionName(type), " ",
                                                      low.object_id, ": ", FailureName(r.reason), " (",
                                                      r.message, ")"));
  }
  plan_.low.push_back(std::move(low));
  return absl::OkStatus();
}

absl::Status Expert::See(const std::vector<ObjectHandle>& targets, bool ignore_enclosure) {
  std::vector<AgentPose> rejected;
  for (int attempt = 0; attempt < 8; ++attempt) {
    bool all = true;
    for (ObjectHandle t : targets) {
      // an enclosed target can only be predicted; the World judges the rest
      all = all && ((ignore_enclosure && w_.IsEnclosed(t)) ? nav_.VisibleFrom(w_.agent(), t, true)
                                                           : w_.IsVisible(t));
    }
    if (all) return absl::OkStatus();
    if (attempt > 0) {
      rejected.push_back(w_.agent());
      ++plan_.replans;
    }
    absl::StatusOr<std::vector<ActionType>> path =
        nav_.PathToView(w_.agent(), targets, ignore_enclosure, rejected);
    if (!path.ok()) {
      return absl::FailedPreconditionError(
          absl::StrCat("cannot reach a view of ", O(targets[0]).id, ": ", path.status().message()));
    }
    if (path->empty()) rejected.push_back(w_.agent());
    for (ActionType a : *path) {
      if (absl::Status s = Act(a, kNoObject); !s.ok()) return s;
    }
  }
  return absl::FailedPreconditionError(absl::StrCat("no pose the World accepts sees ", O(targets[0]).id));
}

absl::Status Expert::Goto(const std::vector<ObjectHandle>& targets, bool ignore_enclosure,
                          ObjectHandle place) {
  const size_t before = plan_.low.size();
  Begin(SubgoalType::kGotoLocation, {O(place).cls}, "", "", O(place).id);
  if (absl::Status s = See(targets, ignore_enclosure); !s.ok()) return s;
  End();
  // already in view: no walk, no subgoal
  if (plan_.low.size() == before) plan_.high.pop_back();
  return absl::OkStatus();
}

absl::Status Expert::Pickup(ObjectHandle o) {
  const ObjectHandle closed = ClosedParent(o);
  Begin(SubgoalType::kPickupObject, {O(o).cls}, O(o).id, "", O(PlaceOf(o)).id);
  if (closed != kNoObject) {
    if (absl::Status s = Interact(ActionType::kOpenObject, closed); !s.ok()) return s;
  }
  if (absl::Status s = Interact(ActionType::kPickupObject, o); !s.ok()) return s;
  if (closed != kNoObject) {
    if (absl::Status s = Interact(ActionType::kCloseObject, closed); !s.ok()) return s;
  }
  End();
  return absl::OkStatus();
}

absl::Status Expert::GotoAndPickup(ObjectHandle o) {
  const ObjectHandle closed = ClosedParent(o);
  std::vector<ObjectHandle> targets = {o};
  if (closed != kNoObject) targets.push_back(closed);
  if (absl::Status s = Goto(targets, closed != kNoObject, PlaceOf(o)); !s.ok()) return s;
  return Pickup(o);
}

absl::Status Expert::Put(ObjectHandle r) {
  const ObjectHandle held = w_.held();
  Begin(SubgoalType::kPutObject, {O(held).cls, O(r).cls}, O(held).id, O(r).id, O(r).id);
  const bool closed = O(r).Is(kOpenable) && !O(r).open;
  if (closed) {
    if (absl::Status s = Interact(ActionType::kOpenObject, r); !s.ok()) return s;
  }
  if (absl::Status s = Interact(ActionType::kPutObject, r); !s.ok()) return s;
  if (closed) {
    if (absl::Status s = Interact(ActionType::kCloseObject, r); !s.ok()) return s;
  }
  End();
  return absl::OkStatus();
}

absl::Status Expert::Heat(ObjectHandle o, ObjectHandle m) {
  Begin(SubgoalType::kHeatObject, {O(o).cls}, O(o).id, O(m).id, O(m).id);
  const std::pair<ActionType, ObjectHandle> steps[] = {
      {ActionType::kOpenObject, m},     {ActionType::kPutObject, m},       {ActionType::kCloseObject, m},
      {ActionType::kToggleObjectOn, m}, {ActionType::kToggleObjectOff, m}, {ActionType::kOpenObject, m},
      {ActionType::kPickupObject, o},   {ActionType::kCloseObject, m}};
  for (const auto& [type, target] : steps) {
    if (type == ActionType::kOpenObject && O(m).open) continue;
    if (absl::Status s = Interact(type, target); !s.ok()) return s;
  }
  End();
  return absl::OkStatus();
}

absl::Status Expert::Cool(ObjectHandle o, ObjectHandle f) {
  Begin(SubgoalType::kCoolObject, {O(o).cls}, O(o).id, O(f).id, O(f).id);
  const std::pair<ActionType, ObjectHandle> steps[] = {
      {ActionType::kOpenObject, f}, {ActionType::kPutObject, f},    {ActionType::kCloseObject, f},
      {ActionType::kOpenObject, f}, {ActionType::kPickupObject, o}, {ActionType::kCloseObject, f}};
  for (const auto& [type, target] : steps) {
    if (type == ActionType::kOpenObject && O(f).open) continue;
    if (absl::Status s = Interact(type, target); !s.ok()) return s;
  }
  End();
  return absl::OkStatus();
}

absl::Status Expert::Clean(ObjectHandle o, ObjectHandle basin, ObjectHandle faucet) {
  Begin(SubgoalType::kCleanObject, {O(o).cls}, O(o).id, O(basin).id, O(basin).id);
  const std::pair<ActionType, ObjectHandle> steps[] = {{ActionType::kPutObject, basin},
                                                       {ActionType::kToggleObjectOn, faucet},
                                                       {ActionType::kToggleObjectOff, faucet},
                                                       {ActionType::kPickupObject, o}};
  for (const auto& [type, target] : steps) {
    if (absl::Status s = Interact(type, target); !s.ok()) return s;
  }
  End();
  return absl::OkStatus();
}

absl::StatusOr<ObjectHandle> Expert::SliceAndTakePiece(ObjectHandle whole, ObjectHandle knife) {
  if (absl::Status s = GotoAndPickup(knife); !s.ok()) return s;
  const ObjectHandle rest = O(whole).parent;
  if (absl::Status s = Goto({whole}, false, PlaceOf(whole)); !s.ok()) return s;
  Begin(SubgoalType::kSliceObject, {O(whole).cls}, O(whole).id, "", O(PlaceOf(whole)).id);
  if (absl::Status s = Interact(ActionType::kSliceObject, whole); !s.ok()) return s;
  End();
  // the knife goes down where the whole lay, as ALFRED's expert does
  if (absl::Status s = Put(rest); !s.ok()) return s;
  const std::string prefix = absl::StrCat(O(whole).id, "|");
  ObjectHandle piece = kNoObject;
  for (const Object& o : w_.objects()) {
    if (o.removed || o.id.compare(0, prefix.size(), prefix) != 0) continue;
    if (piece == kNoObject || (w_.IsVisible(o.handle) && !w_.IsVisible(piece))) piece = o.handle;
  }
  if (piece == kNoObject) return absl::FailedPreconditionError("slicing made no pieces");
  if (absl::Status s = Pickup(piece); !s.ok()) return s;
  return piece;
}

absl::Status Expert::Run(const TaskSpec& task, const TaskBindings& b) {
  std::vector<ObjectHandle> objs;
  for (const std::string& id : b.objects) objs.push_back(H(id));
  for (ObjectHandle h : objs) {
    if (h == kNoObject) return absl::InvalidArgumentError("a bound object id is not in the scene");
  }
  if (objs.empty()) return absl::InvalidArgumentError("bindings.objects is empty");
  const ObjectHandle parent = H(b.parent);
  // obtain the (first) target object in hand
  if (task.sliced) {
    absl::StatusOr<ObjectHandle> piece = SliceAndTakePiece(objs[0], H(b.knife));
    if (!piece.ok()) return piece.status();
  } else if (absl::Status s = GotoAndPickup(objs[0]); !s.ok()) {
    return s;
  }
  const ObjectHandle obj = w_.held();
  absl::Status s;
  switch (task.type) {
    case TaskType::kPickAndPlaceSimple:
      break;
    case TaskType::kPickTwoObjAndPlace:
      if (objs.size() < 2) return absl::InvalidArgumentError("pick_two_obj_and_place needs two objects");
      if (s = Goto({parent}, false, parent); s.ok()) s = Put(parent);
      if (s.ok()) s = GotoAndPickup(objs[1]);
      break;
    case TaskType::kLookAtObjInLight: {
      const ObjectHandle lamp = H(b.toggle);
      if (s = Goto({lamp}, false, lamp); s.ok()) {
        Begin(SubgoalType::kToggleObject, {O(lamp).cls}, O(lamp).id, "", O(lamp).id);
        s = Interact(ActionType::kToggleObjectOn, lamp);
        End();
      }
      break;
    }
    case TaskType::kPickCleanThenPlaceInRecep: {
      const ObjectHandle basin = H(b.appliance), faucet = H(b.faucet);
      if (s = Goto({basin, faucet}, false, basin); s.ok()) s = Clean(obj, basin, faucet);
      break;
    }
    case TaskType::kPickHeatThenPlaceInRecep:
      if (s = Goto({H(b.appliance)}, false, H(b.appliance)); s.ok()) s = Heat(obj, H(b.appliance));
      break;
    case TaskType::kPickCoolThenPlaceInRecep:
      if (s = Goto({H(b.appliance)}, false, H(b.appliance)); s.ok()) s = Cool(obj, H(b.appliance));
      break;
    case TaskType::kPickAndPlaceWithMovableRecep: {
      const ObjectHandle m = H(b.mrecep);
      if (s = Goto({m}, false, PlaceOf(m)); s.ok()) s = Put(m);
      if (s.ok()) s = Pickup(m);
      break;
    }
  }
  if (!s.ok()) return s;
  if (task.type != TaskType::kLookAtObjInLight) {
    if (s = Goto({parent}, false, parent); s.ok()) s = Put(parent);
    if (!s.ok()) return s;
  }
  Begin(SubgoalType::kNoOp, {}, "", "", "");
  End();
  const GoalStatus g = EvaluateGoal(task, w_);
  if (!g.success()) {
    return absl::InternalError(
        absl::StrCat("the expert ends with ", g.met, " of ", g.total, " goal conditions"));
  }
  return absl::OkStatus();
}

}  // namespace

const char* SubgoalName(SubgoalType t) {
  const int i = static_cast<int>(t);
  return (i >= 0 && i <= static_cast<int>(SubgoalType::kNoOp)) ? kSubgoalNames[i] : "";
}

absl::StatusOr<SubgoalType> SubgoalFromName(absl::string_view name) {
  for (int i = 0; i <= static_cast<int>(SubgoalType::kNoOp); ++i) {
    if (name == kSubgoalNames[i]) return static_cast<SubgoalType>(i);
  }
  return absl::InvalidArgumentError(
      absl::StrCat("high-level action \"", std::string(name.data(), name.size()), "\" is not ALFRED's"));
}

absl::StatusOr<ExpertPlan> PlanExpert(const SceneSpec& scene, const TaskSpec& task,
                                      const TaskBindings& bindings) {
  absl::StatusOr<std::unique_ptr<World>> world = World::Create(scene);
  if (!world.ok()) return world.status();
  Expert expert(world->get(), scene);
  if (absl::Status s = expert.Run(task, bindings); !s.ok()) return s;
  return std::move(expert.plan());
}

std::vector<ExpertStep> ToExpertSteps(const ExpertPlan& plan) {
  std::vector<ExpertStep> out;
  out.reserve(plan.low.size());
  for (const LowAction& a : plan.low) out.push_back({a.type, a.object_id, a.high_idx});
  return out;
}

}  // namespace embert::sim::procgen
