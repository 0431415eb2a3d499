// traj_data.json writing and reading for procedural tasks.
#include "embert/sim/procgen/traj_json.h"

#include <cctype>
#include <cstdio>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "nlohmann/json.hpp"

namespace embert::sim::procgen {
namespace {

using Json = nlohmann::json;

std::string Lower(const std::string& s) {
  std::string out = s;
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string ClassOrNone(ObjectClass c) { return c == ObjectClass::kNone ? "" : ClassName(c); }

const char* DiscreteName(ActionType a) {
  switch (a) {
    case ActionType::kMoveAhead:
      return "MoveAhead_25";
    case ActionType::kRotateLeft:
      return "RotateLeft_90";
    case ActionType::kRotateRight:
      return "RotateRight_90";
    case ActionType::kLookUp:
      return "LookUp_15";
    case ActionType::kLookDown:
      return "LookDown_15";
    default:
      return ActionName(a);
  }
}

Json PoseJson(const AgentPose& p) { return Json::array({p.cell.gx, p.cell.gz, p.yaw, p.horizon}); }

Json SceneJson(const SceneSpec& s) {
  Json cells = Json::array();
  for (const GridCell& c : s.reachable) cells.push_back(Json::array({c.gx, c.gz}));
  Json objects = Json::array();
  for (const ObjectSpec& o : s.objects) {
    objects.push_back({{"id", o.id},
                       {"class", ClassName(o.cls)},
                       {"center", Json::array({o.center.x, o.center.y, o.center.z})},
                       {"extents", Json::array({o.extents.x, o.extents.y, o.extents.z})},
                       {"yaw", o.yaw},
                       {"parent", o.parent_id},
                       {"open", o.open},
                       {"toggled", o.toggled},
                       {"dirty", o.dirty}});
  }
  return {{"name", s.name},
          {"reachable", cells},
          {"objects", objects},
          {"agent", PoseJson(s.agent)},
          {"camera_height", s.camera_height},
          {"room_temperature", s.room_temperature}};
}

Json HighJson(const Subgoal& g, int idx) {
  Json args = Json::array();
  for (ObjectClass c : g.args) args.push_back(Lower(ClassName(c)));
  Json planner = {{"action", SubgoalName(g.type)}};
  switch (g.type) {
    case SubgoalType::kGotoLocation:
      planner["location"] =
          absl::StrCat("loc|", g.end.cell.gx, "|", g.end.cell.gz, "|", g.end.yaw / 90, "|", g.end.horizon);
      break;
    case SubgoalType::kNoOp:
      planner = {{"action", "End"}, {"value", 1}};
      break;
    default:
      planner["objectId"] = g.object_id;
      if (!g.receptacle_id.empty()) planner["receptacleObjectId"] = g.receptacle_id;
      break;
  }
  return {{"discrete_action", {{"action", SubgoalName(g.type)}, {"args", args}}},
          {"high_idx", idx},
          {"planner_action", planner}};
}

Json LowJson(const LowAction& a) {
  Json api = {{"action", ActionName(a.type)}};
  if (!IsInteraction(a.type)) {
    api["forceAction"] = true;
  } else if (a.type == ActionType::kPutObject) {
    api["objectId"] = a.held_id;
    api["receptacleObjectId"] = a.object_id;
    api["forceAction"] = true;
    api["placeStationary"] = true;
  } else {
    api["objectId"] = a.object_id;
  }
  return {{"api_action", api},
          {"discrete_action", {{"action", DiscreteName(a.type)}, {"args", Json::object()}}},
          {"high_idx", a.high_idx}};
}

// --- reading: each getter names the field it failed on ---

absl::Status Bad(const std::string& field, const std::string& why) {
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", why));
}

absl::StatusOr<const Json*> Field(const Json& j, const char* key, const std::string& where) {
  if (!j.is_object()) return Bad(where, "is not an object");
  auto it = j.find(key);
  if (it == j.end()) return Bad(absl::StrCat(where, ".", key), "is missing");
  return &*it;
}

absl::StatusOr<std::string> Str(const Json& j, const char* key, const std::string& where) {
  auto f = Field(j, key, where);
  if (!f.ok()) return f.status();
  if (!(*f)->is_string()) return Bad(absl::StrCat(where, ".", key), "is not a string");
  return (*f)->get<std::string>();
}

absl::StatusOr<double> Num(const Json& j, const std::string& where) {
  if (!j.is_number()) return Bad(where, "is not a number");
  return j.get<double>();
}

absl::StatusOr<int> Int(const Json& j, const std::string& where, int lo, int hi) {
  if (!j.is_number_integer()) return Bad(where, "is not an integer");
  const int64_t v = j.get<int64_t>();
  if (v < lo || v > hi) return Bad(where, absl::StrCat(v, " is outside [", lo, ", ", hi, "]"));
  return static_cast<int>(v);
}

absl::StatusOr<bool> Bool(const Json& j, const char* key, const std::string& where) {
  auto f = Field(j, key, where);
  if (!f.ok()) return f.status();
  if (!(*f)->is_boolean()) return Bad(absl::StrCat(where, ".", key), "is not a boolean");
  return (*f)->get<bool>();
}

absl::StatusOr<const Json*> Array(const Json& j, const char* key, const std::string& where, size_t max) {
  auto f = Field(j, key, where);
  if (!f.ok()) return f.status();
  if (!(*f)->is_array()) return Bad(absl::StrCat(where, ".", key), "is not an array");
  if ((*f)->size() > max)
    return Bad(absl::StrCat(where, ".", key), absl::StrCat("has more than ", max, " entries"));
  return *f;
}

absl::StatusOr<ObjectClass> ClassOf(const std::string& name, const std::string& where, bool allow_none) {
  if (name.empty() && allow_none) return ObjectClass::kNone;
  auto c = ClassFromName(name);
  if (!c.ok()) return Bad(where, std::string(c.status().message()));
  return *c;
}

absl::StatusOr<ObjectClass> ClassOfLower(const std::string& name, const std::string& where) {
  for (int i = 1; i < kNumObjectClasses; ++i) {
    if (Lower(ClassName(static_cast<ObjectClass>(i))) == name) return static_cast<ObjectClass>(i);
  }
  return Bad(where, absl::StrCat("\"", name, "\" is not a class"));
}

absl::StatusOr<Vec3> Vec(const Json& j, const char* key, const std::string& where) {
  auto a = Array(j, key, where, 3);
  if (!a.ok()) return a.status();
  if ((*a)->size() != 3) return Bad(absl::StrCat(where, ".", key), "must have 3 numbers");
  Vec3 v;
  double* out[3] = {&v.x, &v.y, &v.z};
  for (int i = 0; i < 3; ++i) {
    auto n = Num((**a)[static_cast<size_t>(i)], absl::StrCat(where, ".", key, "[", i, "]"));
    if (!n.ok()) return n.status();
    *out[i] = *n;
  }
  return v;
}

absl::StatusOr<AgentPose> Pose(const Json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 4) return Bad(where, "must be [gx, gz, yaw, horizon]");
  AgentPose p;
  int* out[4] = {&p.cell.gx, &p.cell.gz, &p.yaw, &p.horizon};
  for (int i = 0; i < 4; ++i) {
    auto v = Int(j[static_cast<size_t>(i)], absl::StrCat(where, "[", i, "]"), -100000, 100000);
    if (!v.ok()) return v.status();
    *out[i] = *v;
  }
  return p;
}

#define EMBERT_ASSIGN(lhs, expr)      \
  do {                                \
    auto _v = (expr);                 \
    if (!_v.ok()) return _v.status(); \
    lhs = *std::move(_v);             \
  } while (0)

absl::StatusOr<SceneSpec> ReadScene(const Json& j) {
  const std::string w = "procgen.scene";
  SceneSpec s;
  EMBERT_ASSIGN(s.name, Str(j, "name", w));
  const Json* cells;
  EMBERT_ASSIGN(cells, Array(j, "reachable", w, 1 << 16));
  for (size_t i = 0; i < cells->size(); ++i) {
    const Json& c = (*cells)[i];
    const std::string cw = absl::StrCat(w, ".reachable[", i, "]");
    if (!c.is_array() || c.size() != 2) return Bad(cw, "must be [gx, gz]");
    GridCell g;
    EMBERT_ASSIGN(g.gx, Int(c[0], cw, -10000, 10000));
    EMBERT_ASSIGN(g.gz, Int(c[1], cw, -10000, 10000));
    s.reachable.push_back(g);
  }
  const Json* objects;
  EMBERT_ASSIGN(objects, Array(j, "objects", w, 4096));
  for (size_t i = 0; i < objects->size(); ++i) {
    const Json& o = (*objects)[i];
    const std::string ow = absl::StrCat(w, ".objects[", i, "]");
    ObjectSpec spec;
    std::string cls;
    EMBERT_ASSIGN(spec.id, Str(o, "id", ow));
    EMBERT_ASSIGN(cls, Str(o, "class", ow));
    EMBERT_ASSIGN(spec.cls, ClassOf(cls, ow + ".class", false));
    EMBERT_ASSIGN(spec.center, Vec(o, "center", ow));
    EMBERT_ASSIGN(spec.extents, Vec(o, "extents", ow));
    const Json* yaw;
    EMBERT_ASSIGN(yaw, Field(o, "yaw", ow));
    EMBERT_ASSIGN(spec.yaw, Num(*yaw, ow + ".yaw"));
    EMBERT_ASSIGN(spec.parent_id, Str(o, "parent", ow));
    EMBERT_ASSIGN(spec.open, Bool(o, "open", ow));
    EMBERT_ASSIGN(spec.toggled, Bool(o, "toggled", ow));
    EMBERT_ASSIGN(spec.dirty, Bool(o, "dirty", ow));
    s.objects.push_back(std::move(spec));
  }
  const Json* agent;
  EMBERT_ASSIGN(agent, Field(j, "agent", w));
  EMBERT_ASSIGN(s.agent, Pose(*agent, w + ".agent"));
  const Json* h;
  EMBERT_ASSIGN(h, Field(j, "camera_height", w));
  EMBERT_ASSIGN(s.camera_height, Num(*h, w + ".camera_height"));
  EMBERT_ASSIGN(h, Field(j, "room_temperature", w));
  EMBERT_ASSIGN(s.room_temperature, Num(*h, w + ".room_temperature"));
  if (absl::Status st = s.Validate(); !st.ok()) return Bad(w, std::string(st.message()));
  return s;
}

absl::Status ReadPlan(const Json& root, const Json& pg, GeneratedTask* t) {
  const Json* plan;
  EMBERT_ASSIGN(plan, Field(root, "plan", ""));
  const Json* high;
  EMBERT_ASSIGN(high, Array(*plan, "high_pddl", "plan", 1000));
  const Json* poses;
  EMBERT_ASSIGN(poses, Array(pg, "subgoals", "procgen", 1000));
  if (poses->size() != high->size())
    return Bad("procgen.subgoals", "must have one entry per plan.high_pddl entry");
  for (size_t i = 0; i < high->size(); ++i) {
    const std::string w = absl::StrCat("plan.high_pddl[", i, "]");
    const Json& h = (*high)[i];
    Subgoal g;
    const Json* da;
    EMBERT_ASSIGN(da, Field(h, "discrete_action", w));
    std::string name;
    EMBERT_ASSIGN(name, Str(*da, "action", w + ".discrete_action"));
    EMBERT_ASSIGN(g.type, SubgoalFromName(name));
    const Json* args;
    EMBERT_ASSIGN(args, Array(*da, "args", w + ".discrete_action", 4));
    for (size_t k = 0; k < args->size(); ++k) {
      const std::string aw = absl::StrCat(w, ".discrete_action.args[", k, "]");
      if (!(*args)[k].is_string()) return Bad(aw, "is not a string");
      ObjectClass c;
      EMBERT_ASSIGN(c, ClassOfLower((*args)[k].get<std::string>(), aw));
      g.args.push_back(c);
    }
    const Json* pa;
    EMBERT_ASSIGN(pa, Field(h, "planner_action", w));
    if (g.type != SubgoalType::kGotoLocation && g.type != SubgoalType::kNoOp) {
      EMBERT_ASSIGN(g.object_id, Str(*pa, "objectId", w + ".planner_action"));
      if (pa->contains("receptacleObjectId")) {
        EMBERT_ASSIGN(g.receptacle_id, Str(*pa, "receptacleObjectId", w + ".planner_action"));
      }
    }
    const Json& p = (*poses)[i];
    const std::string pw = absl::StrCat("procgen.subgoals[", i, "]");
    EMBERT_ASSIGN(g.place_id, Str(p, "place", pw));
    const Json* f;
    EMBERT_ASSIGN(f, Field(p, "start", pw));
    EMBERT_ASSIGN(g.start, Pose(*f, pw + ".start"));
    EMBERT_ASSIGN(f, Field(p, "end", pw));
    EMBERT_ASSIGN(g.end, Pose(*f, pw + ".end"));
    t->expert.high.push_back(std::move(g));
  }
  const Json* low;
  EMBERT_ASSIGN(low, Array(*plan, "low_actions", "plan", 5000));
  for (size_t i = 0; i < low->size(); ++i) {
    const std::string w = absl::StrCat("plan.low_actions[", i, "]");
    const Json& l = (*low)[i];
    const Json* api;
    EMBERT_ASSIGN(api, Field(l, "api_action", w));
    std::string name;
    EMBERT_ASSIGN(name, Str(*api, "action", w + ".api_action"));
    LowAction a;
    auto type = ActionFromName(name);
    if (!type.ok()) return Bad(w + ".api_action.action", std::string(type.status().message()));
    a.type = *type;
    const Json* hi;
    EMBERT_ASSIGN(hi, Field(l, "high_idx", w));
    EMBERT_ASSIGN(a.high_idx, Int(*hi, w + ".high_idx", 0, static_cast<int>(high->size()) - 1));
    if (a.type == ActionType::kPutObject) {
      EMBERT_ASSIGN(a.held_id, Str(*api, "objectId", w + ".api_action"));
      EMBERT_ASSIGN(a.object_id, Str(*api, "receptacleObjectId", w + ".api_action"));
    } else if (IsInteraction(a.type)) {
      EMBERT_ASSIGN(a.object_id, Str(*api, "objectId", w + ".api_action"));
    }
    t->expert.low.push_back(std::move(a));
  }
  return absl::OkStatus();
}

// an array of at most `max` strings
absl::StatusOr<std::vector<std::string>> Strings(const Json& j, const char* key, const std::string& where,
                                                 size_t max) {
  const Json* a;
  EMBERT_ASSIGN(a, Array(j, key, where, max));
  std::vector<std::string> out;
  for (const Json& s : *a) {
    if (!s.is_string()) return Bad(absl::StrCat(where, ".", key), "holds a non-string");
    out.push_back(s.get<std::string>());
  }
  return out;
}

// task_id, task_type and pddl_params: the task the file poses
absl::Status ReadTask(const Json& root, GeneratedTask* t) {
  EMBERT_ASSIGN(t->task_id, Str(root, "task_id", ""));
  std::string type;
  EMBERT_ASSIGN(type, Str(root, "task_type", ""));
  auto tt = TaskTypeFromName(type);
  if (!tt.ok()) return Bad("task_type", std::string(tt.status().message()));
  t->task.type = *tt;
  const Json* pp;
  EMBERT_ASSIGN(pp, Field(root, "pddl_params", ""));
  std::string name;
  EMBERT_ASSIGN(name, Str(*pp, "object_target", "pddl_params"));
  EMBERT_ASSIGN(t->task.object, ClassOf(name, "pddl_params.object_target", false));
  EMBERT_ASSIGN(name, Str(*pp, "parent_target", "pddl_params"));
  EMBERT_ASSIGN(t->task.parent, ClassOf(name, "pddl_params.parent_target", true));
  EMBERT_ASSIGN(name, Str(*pp, "toggle_target", "pddl_params"));
  EMBERT_ASSIGN(t->task.toggle, ClassOf(name, "pddl_params.toggle_target", true));
  EMBERT_ASSIGN(name, Str(*pp, "mrecep_target", "pddl_params"));
  EMBERT_ASSIGN(t->task.mrecep, ClassOf(name, "pddl_params.mrecep_target", true));
  EMBERT_ASSIGN(t->task.sliced, Bool(*pp, "object_sliced", "pddl_params"));
  if (absl::Status s = t->task.Validate(); !s.ok()) return Bad("pddl_params", std::string(s.message()));
  return absl::OkStatus();
}

// procgen: where the task came from (split, layout, seed, index) and its scene
absl::Status ReadOrigin(const Json& pg, GeneratedTask* t) {
  std::string name;
  EMBERT_ASSIGN(name, Str(pg, "split", "procgen"));
  EMBERT_ASSIGN(t->split, SplitFromName(name));
  EMBERT_ASSIGN(name, Str(pg, "room_kind", "procgen"));
  EMBERT_ASSIGN(t->layout.kind, RoomKindFromName(name));
  const Json* f;
  EMBERT_ASSIGN(f, Field(pg, "layout_index", "procgen"));
  EMBERT_ASSIGN(t->layout.index, Int(*f, "procgen.layout_index", 0, kTrainLayouts + kHeldOutLayouts - 1));
  EMBERT_ASSIGN(name, Str(pg, "seed", "procgen"));
  try {
    size_t used = 0;
    t->seed = std::stoull(name, &used);
    if (used != name.size()) return Bad("procgen.seed", "is not a decimal number");
  } catch (...) {
    return Bad("procgen.seed", "is not a decimal number");
  }
  EMBERT_ASSIGN(f, Field(pg, "index", "procgen"));
  EMBERT_ASSIGN(t->index, Int(*f, "procgen.index", 0, 1 << 30));
  EMBERT_ASSIGN(f, Field(pg, "scene", "procgen"));
  EMBERT_ASSIGN(t->scene, ReadScene(*f));
  return absl::OkStatus();
}

// procgen.bindings: the scene ids the task's roles are bound to
absl::Status ReadBindings(const Json& pg, TaskBindings* b) {
  const Json* bj;
  EMBERT_ASSIGN(bj, Field(pg, "bindings", "procgen"));
  EMBERT_ASSIGN(b->objects, Strings(*bj, "objects", "procgen.bindings", 2));
  std::string* fields[] = {&b->parent, &b->mrecep, &b->toggle, &b->appliance, &b->faucet, &b->knife};
  const char* keys[] = {"parent", "mrecep", "toggle", "appliance", "faucet", "knife"};
  for (int i = 0; i < 6; ++i) EMBERT_ASSIGN(*fields[i], Str(*bj, keys[i], "procgen.bindings"));
  return absl::OkStatus();
}

// every expert id must name an object of the scene or a piece slicing makes
absl::Status CheckPlanIds(const GeneratedTask& t) {
  auto known = [&](const std::string& id) {
    if (id.empty()) return true;
    for (const ObjectSpec& o : t.scene.objects) {
      if (o.id == id || (id.size() > o.id.size() && id.compare(0, o.id.size() + 1, o.id + "|") == 0))
        return true;
    }
    return false;
  };
  for (size_t i = 0; i < t.expert.low.size(); ++i) {
    const LowAction& a = t.expert.low[i];
    if (!known(a.object_id) || !known(a.held_id)) {
      return Bad(absl::StrCat("plan.low_actions[", i, "].api_action.objectId"),
                 absl::StrCat("\"", known(a.object_id) ? a.held_id : a.object_id, "\" names no object"));
    }
  }
  for (size_t i = 0; i < t.expert.high.size(); ++i) {
    const Subgoal& g = t.expert.high[i];
    if (!known(g.object_id) || !known(g.receptacle_id) || !known(g.place_id)) {
      return Bad(absl::StrCat("plan.high_pddl[", i, "].planner_action.objectId"),
                 "names no object of the scene");
    }
  }
  return absl::OkStatus();
}

// turk_annotations: the language, one entry per annotator
absl::Status ReadAnnotations(const Json& root, GeneratedTask* t) {
  const Json* ta;
  EMBERT_ASSIGN(ta, Field(root, "turk_annotations", ""));
  const Json* anns;
  EMBERT_ASSIGN(anns, Array(*ta, "anns", "turk_annotations", 64));
  for (size_t i = 0; i < anns->size(); ++i) {
    const std::string w = absl::StrCat("turk_annotations.anns[", i, "]");
    Annotation a;
    EMBERT_ASSIGN(a.task_desc, Str((*anns)[i], "task_desc", w));
    EMBERT_ASSIGN(a.high_descs, Strings((*anns)[i], "high_descs", w, 1000));
    t->annotations.push_back(std::move(a));
  }
  return absl::OkStatus();
}

}  // namespace

std::string GeneratedTask::Name() const {
  const std::string obj = absl::StrCat(ClassName(task.object), task.sliced ? "Sliced" : "");
  const std::string mrecep = task.mrecep == ObjectClass::kNone ? "None" : ClassName(task.mrecep);
  const ObjectClass p = task.type == TaskType::kLookAtObjInLight ? task.toggle : task.parent;
  return absl::StrCat(TaskTypeName(task.type), "-", obj, "-", mrecep, "-",
                      p == ObjectClass::kNone ? "None" : ClassName(p), "-", LayoutNumber(layout), "/",
                      task_id);
}

std::string ToTrajJson(const GeneratedTask& t) {
  Json poses = Json::array(), toggles = Json::array();
  for (const ObjectSpec& o : t.scene.objects) {
    if (HasFlags(o.cls, kPickupable)) {
      poses.push_back({{"objectName", o.id},
                       {"position", {{"x", o.center.x}, {"y", o.center.y}, {"z", o.center.z}}},
                       {"rotation", {{"x", 0.0}, {"y", o.yaw}, {"z", 0.0}}}});
    }
    if (o.toggled) toggles.push_back({{"objectType", ClassName(o.cls)}, {"isOn", true}});
  }
  Json high = Json::array(), subgoals = Json::array();
  for (size_t i = 0; i < t.expert.high.size(); ++i) {
    const Subgoal& g = t.expert.high[i];
    high.push_back(HighJson(g, static_cast<int>(i)));
    subgoals.push_back({{"place", g.place_id}, {"start", PoseJson(g.start)}, {"end", PoseJson(g.end)}});
  }
  Json low = Json::array();
  for (const LowAction& a : t.expert.low) low.push_back(LowJson(a));
  Json anns = Json::array();
  for (const Annotation& a : t.annotations) {
    anns.push_back(
        {{"task_desc", a.task_desc}, {"high_descs", a.high_descs}, {"votes", Json::array({1, 1, 1})}});
  }
  const TaskBindings& b = t.bindings;
  Json j = {{"task_id", t.task_id},
            {"task_type", TaskTypeName(t.task.type)},
            {"pddl_params",
             {{"object_target", ClassName(t.task.object)},
              {"parent_target", ClassOrNone(t.task.parent)},
              {"toggle_target", ClassOrNone(t.task.toggle)},
              {"mrecep_target", ClassOrNone(t.task.mrecep)},
              {"object_sliced", t.task.sliced}}},
            {"scene",
             {{"floor_plan", LayoutName(t.layout)},
              {"scene_num", LayoutNumber(t.layout)},
              {"init_action",
               {{"action", "TeleportFull"},
                {"horizon", t.scene.agent.horizon},
                {"rotateOnTeleport", true},
                {"rotation", t.scene.agent.yaw},
                {"x", t.scene.agent.cell.gx * kGridSize},
                {"y", 0.9009992},
                {"z", t.scene.agent.cell.gz * kGridSize}}},
              {"object_poses", poses},
              {"object_toggles", toggles},
              {"dirty_and_empty", false},
              {"random_seed", static_cast<int64_t>(t.seed & 0x7fffffff)}}},
            {"plan", {{"high_pddl", high}, {"low_actions", low}}},
            {"turk_annotations", {{"anns", anns}}},
            {"procgen",
             {{"version", 1},
              {"split", SplitName(t.split)},
              {"room_kind", RoomKindName(t.layout.kind)},
              {"layout_index", t.layout.index},
              {"seed", std::to_string(t.seed)},
              {"index", t.index},
              {"scene", SceneJson(t.scene)},
              {"subgoals", subgoals},
              {"bindings",
               {{"objects", b.objects},
                {"parent", b.parent},
                {"mrecep", b.mrecep},
                {"toggle", b.toggle},
                {"appliance", b.appliance},
                {"faucet", b.faucet},
                {"knife", b.knife}}}}}};
  return j.dump(2) + "\n";
}

absl::StatusOr<GeneratedTask> FromTrajJson(absl::string_view text) {
  const Json root = Json::parse(text.begin(), text.end(), nullptr, false);
  if (root.is_discarded()) return absl::InvalidArgumentError("traj_data.json is not valid JSON");
  if (!root.is_object()) return Bad("traj_data.json", "is not an object");
  GeneratedTask t;
  if (absl::Status s = ReadTask(root, &t); !s.ok()) return s;
  const Json* pg;
  EMBERT_ASSIGN(pg, Field(root, "procgen", ""));
  if (absl::Status s = ReadOrigin(*pg, &t); !s.ok()) return s;
  if (absl::Status s = ReadBindings(*pg, &t.bindings); !s.ok()) return s;
  if (absl::Status s = ReadPlan(root, *pg, &t); !s.ok()) return s;
  if (absl::Status s = CheckPlanIds(t); !s.ok()) return s;
  if (absl::Status s = ReadAnnotations(root, &t); !s.ok()) return s;
  return t;
}

ReplayEpisode ToReplayEpisode(const GeneratedTask& t) {
  ReplayEpisode e;
  e.name = t.Name();
  e.scene = t.scene;
  e.task = t.task;
  e.expert = ToExpertSteps(t.expert);
  if (!t.annotations.empty()) {
    e.goal = t.annotations[0].task_desc;
    e.instructions = t.annotations[0].high_descs;
  }
  return e;
}

}  // namespace embert::sim::procgen
