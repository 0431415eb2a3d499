// The 13 actions and ALFRED's rules for each (DESIGN §4).
#include <algorithm>
#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"
#include "embert/sim/layout.h"
#include "embert/sim/world.h"

namespace embert::sim {
namespace {

ActionResult Fail(FailureReason r, std::string message) {
  ActionResult out;
  out.reason = r;
  out.message = std::move(message);
  return out;
}

ActionResult Ok(ObjectHandle target = kNoObject) {
  ActionResult out;
  out.success = true;
  out.target = target;
  return out;
}

std::string Describe(const Object& o) { return absl::StrCat(ClassName(o.cls), " ", o.id); }

}  // namespace

ActionResult World::Act(const Action& action) {
  ActionResult r;
  switch (action.type) {
    case ActionType::kStop:
      return Ok();
    case ActionType::kMoveAhead:
      r = Move();
      break;
    case ActionType::kRotateLeft:
      agent_.yaw = (agent_.yaw + 270) % 360;
      r = Ok();
      break;
    case ActionType::kRotateRight:
      agent_.yaw = (agent_.yaw + 90) % 360;
      r = Ok();
      break;
    case ActionType::kLookUp:
      r = Look(-kHorizonStep);
      break;
    case ActionType::kLookDown:
      r = Look(kHorizonStep);
      break;
    default: {
      ObjectHandle target = kNoObject;
      r = ResolveTarget(action, &target);
      if (!r.success) break;
      if (std::string why = WhyNotVisible(target); !why.empty()) {
        r = Fail(FailureReason::kNotVisible, absl::StrCat(Describe(*Get(target)), ": ", why));
        r.target = target;
        break;
      }
      switch (action.type) {
        case ActionType::kPickupObject:
          r = Pickup(target);
          break;
        case ActionType::kPutObject:
          r = Put(target);
          break;
        case ActionType::kOpenObject:
          r = OpenClose(target, true);
          break;
        case ActionType::kCloseObject:
          r = OpenClose(target, false);
          break;
        case ActionType::kToggleObjectOn:
          r = Toggle(target, true);
          break;
        case ActionType::kToggleObjectOff:
          r = Toggle(target, false);
          break;
        case ActionType::kSliceObject:
          r = Slice(target);
          break;
        default:
          r = Fail(FailureReason::kNoTarget, "not an interaction");
          break;
      }
      r.target = target;
    }
  }
  if (action.type == ActionType::kRotateLeft || action.type == ActionType::kRotateRight ||
      action.type == ActionType::kMoveAhead) {
    PlaceHeld();
  }
  // every step takes the same simulated time, failed or not
  if (absl::Status s = AdvanceTime(kActionSeconds); !s.ok() && r.success) {
    r = Fail(FailureReason::kNone, std::string(s.message()));
  }
  return r;
}

ActionResult World::Move() {
  static constexpr int kDx[4] = {0, 1, 0, -1};
  static constexpr int kDz[4] = {1, 0, -1, 0};
  const int k = agent_.yaw / 90;
  const GridCell next{agent_.cell.gx + kDx[k], agent_.cell.gz + kDz[k]};
  if (!layout_->IsFree(next)) {
    return Fail(FailureReason::kBlocked,
                absl::StrCat("cell (", next.gx * kGridSize, ", ", next.gz * kGridSize, ") is blocked"));
  }
  agent_.cell = next;
  return Ok();
}

ActionResult World::Look(int delta) {
  const int h = agent_.horizon + delta;
  if (h < kHorizonMin || h > kHorizonMax) {
    return Fail(FailureReason::kHorizonLimit,
                absl::StrCat("horizon ", h, " is outside [", kHorizonMin, ", ", kHorizonMax, "]"));
  }
  agent_.horizon = h;
  return Ok();
}

ActionResult World::ResolveTarget(const Action& action, ObjectHandle* target) const {
  if (action.object != kNoObject) {
    const Object* o = Get(action.object);
    if (o == nullptr || o->removed) {
      return Fail(FailureReason::kUnknownObject,
                  absl::StrCat("object handle ", action.object, " does not exist"));
    }
    *target = action.object;
    return Ok(*target);
  }
  if (action.mask == nullptr || action.instances == nullptr) {
    return Fail(FailureReason::kNoTarget, "an interaction needs an object or a mask");
  }
  constexpr uint32_t kInteractive = kPickupable | kReceptacle | kOpenable | kToggleable | kSliceable;
  auto eligible = [this](ObjectHandle h) {
    const Object* o = Get(h);
    return o != nullptr && !o->removed && !o->held && (ClassInfo(o->cls).flags & kInteractive);
  };
  auto t = ResolveMaskTarget(*action.instances, *action.mask, eligible);
  if (!t.ok()) {
    return Fail(t.status().code() == absl::StatusCode::kNotFound ? FailureReason::kNoObjectUnderMask
                                                                 : FailureReason::kNoTarget,
                std::string(t.status().message()));
  }
  *target = t->handle;
  return Ok(*target);
}

ActionResult World::Pickup(ObjectHandle target) {
  Object& o = *GetMutable(target);
  if (!o.Is(kPickupable)) {
    return Fail(FailureReason::kNotPickupable, absl::StrCat(Describe(o), " is not pickupable"));
  }
  if (held_ != kNoObject) {
    return Fail(FailureReason::kHandFull, absl::StrCat("already holding ", Describe(*Get(held_))));
  }
  Detach(target);
  o.held = true;
  held_ = target;
  PlaceHeld();
  return Ok(target);
}

ActionResult World::Put(ObjectHandle receptacle) {
  if (held_ == kNoObject) return Fail(FailureReason::kHandEmpty, "nothing in hand to put");
  Object& r = *GetMutable(receptacle);
  Object& o = *GetMutable(held_);
  if (!r.Is(kReceptacle)) {
    return Fail(FailureReason::kNotReceptacle, absl::StrCat(Describe(r), " is not a receptacle"));
  }
  if (r.Is(kOpenable) && !r.open) {
    return Fail(FailureReason::kReceptacleClosed, absl::StrCat(Describe(r), " is closed"));
  }
  if (!CanContain(r.cls, o.cls)) {
    return Fail(FailureReason::kClassNotAllowed,
                absl::StrCat(ClassName(r.cls), " does not take ", ClassName(o.cls)));
  }
  const int n = static_cast<int>(r.contents.size());
  if (n >= Capacity(receptacle)) {
    return Fail(FailureReason::kReceptacleFull, absl::StrCat(Describe(r), " is full (", n, " objects)"));
  }
  // place on a grid of slots over the footprint; inside if it closes, on top otherwise
  const int cols = std::max(1, static_cast<int>(std::ceil(std::sqrt(Capacity(receptacle)))));
  const double sx = r.extents.x / cols, sz = r.extents.z / cols;
  const int slot = n % (cols * cols);
  const Vec3 want{r.center.x - r.extents.x / 2 + sx * (slot % cols + 0.5),
                  r.Is(kOpenable) ? r.center.y - r.extents.y / 2 + o.extents.y / 2 + 0.01
                                  : r.center.y + r.extents.y / 2 + o.extents.y / 2,
                  r.center.z - r.extents.z / 2 + sz * (slot / cols + 0.5)};
  const ObjectHandle h = held_;
  MoveTree(h, {want.x - o.center.x, want.y - o.center.y, want.z - o.center.z});
  o.held = false;
  held_ = kNoObject;
  Attach(h, receptacle);
  return Ok(receptacle);
}

ActionResult World::OpenClose(ObjectHandle target, bool open) {
  Object& o = *GetMutable(target);
  if (!o.Is(kOpenable)) {
    return Fail(FailureReason::kNotOpenable, absl::StrCat(Describe(o), " is not openable"));
  }
  if (o.open == open) {
    return Fail(open ? FailureReason::kAlreadyOpen : FailureReason::kAlreadyClosed,
                absl::StrCat(Describe(o), " is already ", open ? "open" : "closed"));
  }
  o.open = open;
  return Ok(target);
}

ActionResult World::Toggle(ObjectHandle target, bool on) {
  Object& o = *GetMutable(target);
  if (!o.Is(kToggleable)) {
    return Fail(FailureReason::kNotToggleable, absl::StrCat(Describe(o), " is not toggleable"));
  }
  if (o.toggled == on) {
    return Fail(on ? FailureReason::kAlreadyOn : FailureReason::kAlreadyOff,
                absl::StrCat(Describe(o), " is already ", on ? "on" : "off"));
  }
  o.toggled = on;
  return Ok(target);
}

ActionResult World::Slice(ObjectHandle target) {
  Object whole = *Get(target);
  if (!whole.Is(kSliceable)) {
    return Fail(FailureReason::kNotSliceable, absl::StrCat(Describe(whole), " is not sliceable"));
  }
  const Object* tool = Get(held_);
  if (tool == nullptr || !tool->Is(kSlicingTool)) {
    return Fail(FailureReason::kNoKnife, "slicing needs a Knife or ButterKnife in hand");
  }
  const ObjectHandle parent = whole.parent;
  Detach(target);
  GetMutable(target)->removed = true;
  const ObjectClass piece = SliceClassOf(whole.cls);
  const int n = SliceCount(whole.cls);
  const ObjectClassInfo& info = ClassInfo(piece);
  // pieces side by side along the whole's z extent, with its temperature and dirt
  for (int i = 0; i < n; ++i) {
    Object s;
    s.cls = piece;
    s.id = absl::StrCat(whole.id, "|", ClassName(piece), "_", i);
    s.extents = {info.extents[0], info.extents[1], info.extents[2]};
    s.center = whole.center;
    s.center.z += (i - (n - 1) / 2.0) * std::max(whole.extents.z / n, 0.005);
    s.yaw = whole.yaw;
    s.sliced = true;
    s.temperature = whole.temperature;
    s.dirt = whole.dirt;
    s.heated = whole.heated && HasFlags(piece, kHeatable);
    s.cooled = whole.cooled && HasFlags(piece, kCoolable);
    s.clean = whole.clean && HasFlags(piece, kCleanable);
    const ObjectHandle h = AddObject(std::move(s));
    if (parent != kNoObject) Attach(h, parent);
  }
  // the set of bodies changed: rebuild the integrator from the current states
  if (absl::Status st = ResetDynamics(); !st.ok()) {
    return Fail(FailureReason::kNone, std::string(st.message()));
  }
  return Ok(target);
}

const char* ActionName(ActionType a) {
  static constexpr const char* kNames[kNumActionTypes] = {
      "MoveAhead",       "RotateLeft",  "RotateRight", "LookUp",      "LookDown",
      "PickupObject",    "PutObject",   "OpenObject",  "CloseObject", "ToggleObjectOn",
      "ToggleObjectOff", "SliceObject", "Stop"};
  const int i = static_cast<int>(a);
  return (i >= 0 && i < kNumActionTypes) ? kNames[i] : "";
}

absl::StatusOr<ActionType> ActionFromName(absl::string_view name) {
  // ALFRED's discrete names carry a suffix: MoveAhead_25, RotateLeft_90, LookDown_15
  const size_t us = name.find('_');
  const absl::string_view base = us == absl::string_view::npos ? name : name.substr(0, us);
  for (int i = 0; i < kNumActionTypes; ++i) {
    if (base == ActionName(static_cast<ActionType>(i))) return static_cast<ActionType>(i);
  }
  return absl::NotFoundError(absl::StrCat("unknown action \"", std::string(name.data(), name.size()), "\""));
}

bool IsInteraction(ActionType a) { return a >= ActionType::kPickupObject && a <= ActionType::kSliceObject; }

bool IsNavigation(ActionType a) { return a <= ActionType::kLookDown; }

const char* FailureName(FailureReason r) {
  switch (r) {
    case FailureReason::kNone:
      return "none";
    case FailureReason::kBlocked:
      return "blocked";
    case FailureReason::kHorizonLimit:
      return "horizon_limit";
    case FailureReason::kNoTarget:
      return "no_target";
    case FailureReason::kUnknownObject:
      return "unknown_object";
    case FailureReason::kNoObjectUnderMask:
      return "no_object_under_mask";
    case FailureReason::kNotVisible:
      return "not_visible";
    case FailureReason::kNotPickupable:
      return "not_pickupable";
    case FailureReason::kHandFull:
      return "hand_full";
    case FailureReason::kHandEmpty:
      return "hand_empty";
    case FailureReason::kNotReceptacle:
      return "not_receptacle";
    case FailureReason::kReceptacleClosed:
      return "receptacle_closed";
    case FailureReason::kReceptacleFull:
      return "receptacle_full";
    case FailureReason::kClassNotAllowed:
      return "class_not_allowed";
    case FailureReason::kNotOpenable:
      return "not_openable";
    case FailureReason::kAlreadyOpen:
      return "already_open";
    case FailureReason::kAlreadyClosed:
      return "already_closed";
    case FailureReason::kNotToggleable:
      return "not_toggleable";
    case FailureReason::kAlreadyOn:
      return "already_on";
    case FailureReason::kAlreadyOff:
      return "already_off";
    case FailureReason::kNotSliceable:
      return "not_sliceable";
    case FailureReason::kNoKnife:
      return "no_knife";
    case FailureReason::kEpisodeOver:
      return "episode_over";
  }
  return "unknown";
}

}  // namespace embert::sim
