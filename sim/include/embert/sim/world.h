// World: the state of one scene (objects, agent, simulated time), its queries
// and the 13 actions with ALFRED's rules. The World owns the Box2D layout and
// the CVODE dynamics. Not thread-safe: use one World per thread.
#ifndef EMBERT_SIM_WORLD_H_
#define EMBERT_SIM_WORLD_H_

#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "embert/sim/action.h"
#include "embert/sim/dynamics.h"
#include "embert/sim/object_class.h"
#include "embert/sim/object_handle.h"
#include "embert/sim/scene_spec.h"

namespace embert::sim {

class Layout;

// One object instance. Positions are the centre of its axis-aligned box.
struct Object {
  ObjectHandle handle = kNoObject;  // stable: index + 1
  ObjectClass cls = ObjectClass::kNone;
  std::string id;
  Vec3 center;
  Vec3 extents;
  double yaw = 0.0;
  ObjectHandle parent = kNoObject;     // the receptacle it is in or on
  std::vector<ObjectHandle> contents;  // direct contents, in placement order
  bool removed = false;                // sliced away (the handle stays reserved)
  bool held = false;                   // in the agent's hand
  bool open = false;
  bool toggled = false;       // isToggled (on)
  bool sliced = false;        // this is a piece made by slicing
  bool heated = false;        // isHeated / isCooked: temperature crossed kHotThreshold once
  bool cooled = false;        // isCooled: temperature crossed kColdThreshold once
  bool clean = false;         // isClean: dirt crossed kCleanThreshold once
  double temperature = 20.0;  // degrees C (heatable/coolable classes)
  double dirt = 0.0;          // 0 clean .. 1 soiled (cleanable classes)

  bool Is(uint32_t flags) const { return HasFlags(cls, flags); }
  bool dirty() const { return dirt > 0.1; }
};

// Thresholds of the discrete states (found by CVODE root-finding).
inline constexpr double kHotThreshold = 60.0;   // degrees C
inline constexpr double kColdThreshold = 8.0;   // degrees C
inline constexpr double kCleanThreshold = 0.1;  // dirt

// Simulated seconds each step (any action but Stop) takes.
inline constexpr double kActionSeconds = 5.0;

class World {
 public:
  // Builds the world of `spec` (validated first). Stores nothing on error.
  static absl::StatusOr<std::unique_ptr<World>> Create(const SceneSpec& spec);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  // objects, by handle; nullptr for kNoObject or an unknown handle.
  const Object* Get(ObjectHandle h) const;
  Object* GetMutable(ObjectHandle h);
  // all objects, removed ones included, in handle order (objects()[h - 1]).
  const std::vector<Object>& objects() const { return objects_; }
  // the handle of the object with this id, or kNoObject.
  ObjectHandle FindById(absl::string_view id) const;

  const AgentPose& agent() const { return agent_; }
  ObjectHandle held() const { return held_; }
  double time() const { return time_; }
  double camera_height() const { return camera_height_; }
  double room_temperature() const { return room_temperature_; }
  const std::string& name() const { return name_; }
  // world position of the camera.
  Vec3 CameraPosition() const;

  // true if the object is not removed or held, not inside a closed
  // receptacle, within kVisibilityDistance of the camera (horizontally, as THOR), inside the 90°
  // frustum at the current horizon and in clear line of sight.
  bool IsVisible(ObjectHandle h) const;
  // the visible objects, in handle order.
  std::vector<ObjectHandle> VisibleObjects() const;
  // true if one of the object's receptacles (transitively) is a closed openable.
  bool IsEnclosed(ObjectHandle h) const;
  // "" if IsVisible(h), else why not ("too far (1.8 m > 1.5 m)", "occluded by ...").
  std::string WhyNotVisible(ObjectHandle h) const;

  // The visibility rule of IsVisible from any pose, in the world's current
  // state, so that a planner can ask "from there?" with the same rule.
  struct Sight {
    enum Kind { kVisible, kGone, kHeld, kEnclosed, kTooFar, kOutsideView, kBlocked };
    Kind kind = kVisible;
    double distance = 0;               // horizontal reach, for kTooFar
    ObjectHandle blocker = kNoObject;  // the first occluder found, for kBlocked
  };
  struct SightQuery {
    bool check_view = true;         // false: any yaw and horizon (reach and occlusion only)
    bool ignore_enclosure = false;  // as if closed receptacles were open
  };
  // The checks run in IsVisible's order: gone, held, enclosed, reach, view, line of sight.
  Sight SightFrom(const AgentPose& pose, ObjectHandle h, SightQuery query) const;
  // true if some corner of `h`'s box lies inside the 90° frustum at `pose`.
  bool InFieldOfView(const AgentPose& pose, ObjectHandle h) const;
  // true if `h` is `ancestor` or lies (transitively) in or on it.
  bool IsInside(ObjectHandle h, ObjectHandle ancestor) const;
  // true if an agent standing on `cell` fits (Box2D overlap test).
  bool IsFree(GridCell cell) const;

  // Executes one step (DESIGN §4). On failure nothing changes but time, and
  // the result says why. Every action except Stop then advances simulated
  // time by kActionSeconds, integrating temperatures and dirt. Stop changes
  // nothing and always succeeds; the Episode decides what it ends.
  ActionResult Act(const Action& action);

  // A 64-bit hash of everything that changes (agent, hand, time, every
  // object's pose, parent and states, bit-exact): equal worlds hash equal.
  uint64_t Hash() const;

 private:
  Vec3 CameraAt(GridCell cell) const;  // the camera above `cell`
  World();
  absl::Status Build(const SceneSpec& spec);

  // action rules (actions.cc)
  ActionResult Move();
  ActionResult Look(int delta);
  ActionResult ResolveTarget(const Action& action, ObjectHandle* target) const;
  ActionResult Pickup(ObjectHandle target);
  ActionResult Put(ObjectHandle receptacle);
  ActionResult OpenClose(ObjectHandle target, bool open);
  ActionResult Toggle(ObjectHandle target, bool on);
  ActionResult Slice(ObjectHandle target);

  // bookkeeping (world.cc)
  void Detach(ObjectHandle h);
  void Attach(ObjectHandle h, ObjectHandle parent);
  void MoveTree(ObjectHandle h, const Vec3& delta);
  void PlaceHeld();
  int Capacity(ObjectHandle receptacle) const;
  ObjectHandle AddObject(Object o);
  absl::Status AdvanceTime(double seconds);
  absl::Status ResetDynamics();
  void SyncBodies();

  std::string name_;
  std::vector<Object> objects_;
  std::unordered_map<std::string, ObjectHandle> by_id_;
  AgentPose agent_;
  ObjectHandle held_ = kNoObject;
  double time_ = 0.0;
  double camera_height_ = 1.576;
  double room_temperature_ = 20.0;
  std::unique_ptr<Layout> layout_;
  std::unique_ptr<Dynamics> dynamics_;
  DynamicsParams dynamics_params_;
  std::vector<ObjectHandle> body_objects_;                      // dynamics body i -> object
  std::vector<Environment> env_;                                // reused every step
  std::vector<DynamicsEvent> events_;                           // reused every step
  std::unordered_map<ObjectHandle, ObjectHandle> sink_faucet_;  // SinkBasin -> its Faucet
};

}  // namespace embert::sim

#endif  // EMBERT_SIM_WORLD_H_
