// Rebuilding an ALFRED episode's scene, task and expert from its files.
#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "embert/sim/alfred.h"
#include "embert/sim/layout.h"

namespace embert::sim {
namespace {

// THOR's agent centre sits this far above the floor; the camera 0.675 m above it
constexpr double kAgentCenterHeight = 0.9009;
constexpr double kCameraAboveAgent = 0.675;

// ALFRED's id format for a position: "+00.69", "-01.25", "00.00"
std::string Coord(double v) {
  const double r = std::round(v * 100.0) / 100.0;
  if (r == 0.0) return "00.00";
  return absl::StrFormat("%c%05.2f", r < 0 ? '-' : '+', std::abs(r));
}

std::string FormatId(const std::string& type, const Vec3& p) {
  return absl::StrCat(type, "|", Coord(p.x), "|", Coord(p.y), "|", Coord(p.z));
}

Vec3 ClassExtents(ObjectClass c) {
  const ObjectClassInfo& i = ClassInfo(c);
  return {i.extents[0], i.extents[1], i.extents[2]};
}

// the box of a fixed object from its id position: pivots near the floor are
// bottoms (tables, fridges, beds), others are centres (cabinets, counter slabs)
Vec3 FixedCenter(ObjectClass c, const Vec3& pivot, double floor_y) {
  const Vec3 e = ClassExtents(c);
  Vec3 center = pivot;
  if (pivot.y - floor_y < 0.15) center.y = pivot.y + e.y / 2;
  return center;
}

double Footprint(const ObjectSpec& o) { return o.extents.x * o.extents.z; }
double Volume(const ObjectSpec& o) { return o.extents.x * o.extents.y * o.extents.z; }

// the receptacle an object starts in or on: the smallest one whose box
// (openables: strictly; others: with a margin and room above) holds its centre
std::string InferParent(const std::vector<ObjectSpec>& objects, size_t self,
                        const std::set<std::string>& not_parents) {
  const ObjectSpec& o = objects[self];
  const double own = Volume(o);
  std::string best;
  double best_area = 1e18;
  for (size_t i = 0; i < objects.size(); ++i) {
    const ObjectSpec& r = objects[i];
    if (i == self || !HasFlags(r.cls, kReceptacle) || not_parents.contains(r.id)) continue;
    // movable receptacles hold only smaller things, so parents never cycle
    if (HasFlags(r.cls, kPickupable) && Volume(r) <= own) continue;
    const Box3 box = Box3::FromCenter(r.center, r.extents);
    const Vec3& p = o.center;
    bool holds;
    if (HasFlags(r.cls, kOpenable)) {
      // inside a closed one means hidden, so demand the inner half of its box
      const Vec3 q{r.extents.x / 4, r.extents.y / 4, r.extents.z / 4};
      holds = p.x >= box.lo.x + q.x && p.x <= box.hi.x - q.x && p.z >= box.lo.z + q.z &&
              p.z <= box.hi.z - q.z && p.y >= box.lo.y + q.y && p.y <= box.hi.y - q.y;
    } else {
      holds = p.x >= box.lo.x - 0.1 && p.x <= box.hi.x + 0.1 && p.z >= box.lo.z - 0.1 &&
              p.z <= box.hi.z + 0.1 && p.y >= box.lo.y - 0.05 && p.y <= box.hi.y + 0.25;
    }
    if (holds && Footprint(r) < best_area) {
      best = r.id;
      best_area = Footprint(r);
    }
  }
  return best;
}

// the cells the expert's own moves stand on, from the start pose
std::vector<GridCell> ExpertCells(const AlfredTrajectory& t, const AgentPose& start) {
  static constexpr int kDx[4] = {0, 1, 0, -1};
  static constexpr int kDz[4] = {1, 0, -1, 0};
  std::vector<GridCell> cells = {start.cell};
  GridCell c = start.cell;
  int k = start.yaw / 90;
  for (const auto& a : t.low_actions) {
    if (a.action == "MoveAhead") {
      c = {c.gx + kDx[k], c.gz + kDz[k]};
      cells.push_back(c);
    } else if (a.action == "RotateLeft") {
      k = (k + 3) % 4;
    } else if (a.action == "RotateRight") {
      k = (k + 1) % 4;
    }
  }
  return cells;
}

absl::StatusOr<ObjectClass> ClassOf(const std::string& name, const char* field) {
  auto c = ClassFromName(name);
  if (!c.ok()) return absl::InvalidArgumentError(absl::StrCat(field, ": ", c.status().message()));
  return *c;
}

absl::StatusOr<TaskSpec> BuildTask(const AlfredTrajectory& t) {
  TaskSpec task;
  auto type = TaskTypeFromName(t.task_type);
  if (!type.ok()) return absl::InvalidArgumentError(std::string(type.status().message()));
  task.type = *type;
  auto object = ClassOf(t.object_target, "pddl_params.object_target");
  if (!object.ok()) return object.status();
  task.object = *object;
  task.sliced = t.object_sliced;
  if (!t.parent_target.empty()) {
    auto c = ClassOf(t.parent_target, "pddl_params.parent_target");
    if (!c.ok()) return c.status();
    task.parent = *c;
  }
  if (!t.toggle_target.empty()) {
    auto c = ClassOf(t.toggle_target, "pddl_params.toggle_target");
    if (!c.ok()) return c.status();
    task.toggle = *c;
  }
  if (!t.mrecep_target.empty()) {
    auto c = ClassOf(t.mrecep_target, "pddl_params.mrecep_target");
    if (!c.ok()) return c.status();
    task.mrecep = *c;
  }
  if (absl::Status s = task.Validate(); !s.ok()) return s;
  return task;
}

// the agent's start pose and camera height from THOR's init_action
void PlaceAgent(const AlfredTrajectory& t, SceneSpec* scene) {
  scene->name = absl::StrCat("FloorPlan", t.scene_num);
  scene->camera_height = t.init_y + kCameraAboveAgent;
  scene->agent.cell = {static_cast<int>(std::lround(t.init_x / kGridSize)),
                       static_cast<int>(std::lround(t.init_z / kGridSize))};
  scene->agent.yaw = ((static_cast<int>(std::lround(t.init_rotation / 90.0)) % 4) + 4) % 4 * 90;
  scene->agent.horizon = static_cast<int>(std::lround(t.init_horizon / kHorizonStep)) * kHorizonStep;
  scene->agent.horizon = std::clamp(scene->agent.horizon, kHorizonMin, kHorizonMax);
}

// free space: the layout grid, plus the cells THOR let the expert stand on
void AddReachable(const AlfredTrajectory& t, const AlfredLayout& layout, SceneSpec* scene,
                  AlfredImportStats* st) {
  std::set<std::pair<int, int>> seen;
  for (const GridCell& c : layout.reachable) {
    if (seen.insert({c.gx, c.gz}).second) scene->reachable.push_back(c);
  }
  for (const GridCell& c : ExpertCells(t, scene->agent)) {
    if (seen.insert({c.gx, c.gz}).second) {
      scene->reachable.push_back(c);
      ++st->added_cells;
    }
  }
}

// the scene's objects as they are rebuilt, each with the raw position of its
// ALFRED id (what the expert's ids are matched against)
class SceneObjects {
 public:
  SceneObjects(SceneSpec* scene, double floor_y, AlfredImportStats* st)
      : scene_(*scene), floor_y_(floor_y), st_(*st) {}

  absl::Status AddReceptacles(const AlfredLayout& layout);
  void AddPickupables(const AlfredTrajectory& t);
  // the scene id of the object an expert id names ("" for ""), adding
  // objects known only from the expert
  absl::StatusOr<std::string> Resolve(const std::string& raw);

 private:
  void Add(ObjectSpec o, const Vec3& pos) {
    o.extents = ClassExtents(o.cls);
    scene_.objects.push_back(std::move(o));
    id_pos_.push_back(pos);
  }

  SceneSpec& scene_;
  const double floor_y_;
  AlfredImportStats& st_;
  std::vector<Vec3> id_pos_;
};

// fixed receptacles at their ids' positions
absl::Status SceneObjects::AddReceptacles(const AlfredLayout& layout) {
  for (const AlfredLayout::Receptacle& r : layout.receptacles) {
    auto id = ParseAlfredId(r.id);
    if (!id.ok()) return id.status();
    auto cls = ClassFromName(id->type);
    if (!cls.ok()) {
      ++st_.skipped_objects;
      continue;
    }
    ObjectSpec o;
    o.cls = *cls;
    o.id = r.id;
    o.center = FixedCenter(*cls, id->position, floor_y_);
    Add(std::move(o), id->position);
  }
  return absl::OkStatus();
}

// pickupables where the episode put them
void SceneObjects::AddPickupables(const AlfredTrajectory& t) {
  for (const AlfredTrajectory::Pose& p : t.object_poses) {
    const std::string type = p.object_name.substr(0, p.object_name.find('_'));
    auto cls = ClassFromName(type);
    if (!cls.ok()) {
      ++st_.skipped_objects;
      continue;
    }
    ObjectSpec o;
    o.cls = *cls;
    // THOR starts boxes and laptops open (the expert only ever closes them)
    o.open = *cls == ObjectClass::kBox || *cls == ObjectClass::kLaptop;
    o.id = FormatId(type, p.position);
    o.center = p.position;
    o.yaw = p.yaw;
    // ALFRED's clean goal always asks for a wash: every cleanable starts soiled
    o.dirty = HasFlags(*cls, kCleanable);
    bool duplicate = false;
    for (const ObjectSpec& q : scene_.objects) duplicate |= q.id == o.id;
    if (duplicate) o.id = absl::StrCat(o.id, "#", scene_.objects.size());
    Add(std::move(o), p.position);
  }
}

// map an id the expert names to a rebuilt object (class and position)
absl::StatusOr<std::string> SceneObjects::Resolve(const std::string& raw) {
  if (raw.empty()) return std::string();
  auto id = ParseAlfredId(raw);
  if (!id.ok()) return id.status();
  // a piece ("Apple|..|AppleSliced_1") is found through its whole ("Apple|..")
  const bool piece = id->part.find('_') != std::string::npos;
  const std::string lookup_type = piece ? id->base.substr(0, id->base.find('|')) : id->type;
  auto cls = ClassFromName(lookup_type);
  if (!cls.ok())
    return absl::InvalidArgumentError(absl::StrCat("expert id \"", raw, "\": ", cls.status().message()));
  std::string found;
  double best = 0.02;
  for (size_t i = 0; i < scene_.objects.size(); ++i) {
    if (scene_.objects[i].cls != *cls) continue;
    const Vec3& q = id_pos_[i];
    const double d = std::max(
        {std::abs(q.x - id->position.x), std::abs(q.y - id->position.y), std::abs(q.z - id->position.z)});
    if (d <= best) found = scene_.objects[i].id, best = d;
  }
  if (found.empty()) {
    // known only from the expert (lamps, faucets): the id carries its position
    ObjectSpec o;
    o.cls = *cls;
    o.id = piece ? id->base : raw;
    o.center = HasFlags(*cls, kPickupable) ? id->position : FixedCenter(*cls, id->position, floor_y_);
    o.dirty = HasFlags(*cls, kCleanable);
    found = o.id;
    Add(std::move(o), id->position);
    ++st_.added_objects;
  }
  // a slice keeps the ALFRED suffix, which World::Slice reproduces
  if (piece) return absl::StrCat(found, "|", id->part);
  return found;
}

// the expert's low actions, their targets resolved to scene ids
absl::StatusOr<std::vector<ExpertStep>> BuildExpert(const AlfredTrajectory& t, SceneObjects* objects) {
  std::vector<ExpertStep> expert;
  for (const auto& a : t.low_actions) {
    auto type = ActionFromName(a.action);
    if (!type.ok()) return absl::InvalidArgumentError(std::string(type.status().message()));
    ExpertStep s;
    s.type = *type;
    s.subgoal = a.high_idx;
    if (IsInteraction(*type)) {
      auto target = objects->Resolve(*type == ActionType::kPutObject ? a.receptacle_id : a.object_id);
      if (!target.ok()) return target.status();
      if (target->empty()) {
        return absl::InvalidArgumentError(absl::StrCat("low action ", a.action, " names no object"));
      }
      s.target_id = *target;
    }
    expert.push_back(std::move(s));
  }
  return expert;
}

// ALFRED's planner never moves an object where it already is, so a receptacle the expert puts
// an object into, with nothing that could change the object's state (a toggle, a close, a
// slice) since the expert first picked it up, is not that object's parent at the start: a cup
// beside a sink must not start in the sink's class-sized box, or the task is done before the
// first step. (A clean, heat or cool task may put its object back where it started.)
// Returns picked-up object -> those receptacles.
std::map<std::string, std::set<std::string>> NotStartParents(const std::vector<ExpertStep>& expert) {
  std::map<std::string, std::set<std::string>> put_into;
  std::map<std::string, bool> changed;  // picked-up object -> a state change since its first pickup
  std::string held;
  for (const ExpertStep& s : expert) {
    switch (s.type) {
      case ActionType::kPickupObject:
        changed.emplace(s.target_id, false);
        held = s.target_id;
        break;
      case ActionType::kToggleObjectOn:
      case ActionType::kToggleObjectOff:
      case ActionType::kCloseObject:
      case ActionType::kSliceObject:
        for (auto& [id, c] : changed) c = true;
        break;
      case ActionType::kPutObject:
        if (!held.empty() && !changed[held]) put_into[held].insert(s.target_id);
        held.clear();
        break;
      default:
        break;
    }
  }
  return put_into;
}

// receptacle links: every pickupable starts in the receptacle that holds it
void LinkParents(const std::map<std::string, std::set<std::string>>& not_start_parents, SceneSpec* scene) {
  static const std::set<std::string> kNone;
  for (size_t i = 0; i < scene->objects.size(); ++i) {
    if (HasFlags(scene->objects[i].cls, kPickupable)) {
      auto it = not_start_parents.find(scene->objects[i].id);
      const std::set<std::string>& not_parents = it == not_start_parents.end() ? kNone : it->second;
      scene->objects[i].parent_id = InferParent(scene->objects, i, not_parents);
    }
  }
}

// switches the episode starts on (lamps, faucets), by class
void ApplyToggles(const AlfredTrajectory& t, SceneSpec* scene) {
  for (const auto& [type, on] : t.object_toggles) {
    for (ObjectSpec& o : scene->objects) {
      if (ClassName(o.cls) == type && HasFlags(o.cls, kToggleable)) o.toggled = on;
    }
  }
}

}  // namespace

absl::StatusOr<ReplayEpisode> BuildAlfredEpisode(const AlfredTrajectory& t, const AlfredLayout& layout,
                                                 const std::string& name, AlfredImportStats* stats) {
  AlfredImportStats local;
  AlfredImportStats& st = stats ? *stats : local;
  ReplayEpisode ep;
  ep.name = name;
  ep.goal = t.goal;
  ep.instructions = t.instructions;
  auto task = BuildTask(t);
  if (!task.ok()) return task.status();
  ep.task = *task;

  SceneSpec& scene = ep.scene;
  PlaceAgent(t, &scene);
  AddReachable(t, layout, &scene, &st);
  SceneObjects objects(&scene, t.init_y - kAgentCenterHeight, &st);
  if (absl::Status s = objects.AddReceptacles(layout); !s.ok()) return s;
  objects.AddPickupables(t);
  auto expert = BuildExpert(t, &objects);
  if (!expert.ok()) return expert.status();
  ep.expert = std::move(*expert);
  LinkParents(NotStartParents(ep.expert), &scene);
  ApplyToggles(t, &scene);
  if (absl::Status s = scene.Validate(); !s.ok()) return s;
  return ep;
}

}  // namespace embert::sim
