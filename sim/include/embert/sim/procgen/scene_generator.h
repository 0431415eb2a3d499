// Procedural scenes of ALFRED's four room kinds (DESIGN §4). A layout
// (room kind, index) fixes the room footprint on the 0.25 m grid and the
// furniture along the walls and in the middle; a content seed then draws the
// pickupable objects (from the classes the room's receptacles take) and the
// agent start. Everything is a pure function of its arguments.
#ifndef EMBERT_SIM_PROCGEN_SCENE_GENERATOR_H_
#define EMBERT_SIM_PROCGEN_SCENE_GENERATOR_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "embert/sim/object_class.h"
#include "embert/sim/procgen/room.h"
#include "embert/sim/scene_spec.h"

namespace embert::sim::procgen {

// What one scene must contain besides the random contents.
struct SceneRequest {
  LayoutId layout;
  uint64_t seed = 0;  // objects and agent start
  // one instance per entry is placed first, on a receptacle whose class is
  // not in avoid_parents (e.g. the task's target receptacle class)
  std::vector<ObjectClass> required;
  std::vector<ObjectClass> avoid_parents;
  // objects of these classes start dirty (cleaning targets)
  std::vector<ObjectClass> dirty;
};

// The furniture of `layout` alone: reachable cells, receptacles, appliances,
// lamps, and an agent start; no pickupable objects. InvalidArgument for a
// layout index out of range.
absl::StatusOr<SceneSpec> GenerateLayout(const LayoutId& layout);

// The full scene of `request`: GenerateLayout plus pickupable objects and the
// agent start drawn from request.seed. FailedPrecondition if a required class
// has no receptacle in this layout that takes it.
absl::StatusOr<SceneSpec> GenerateScene(const SceneRequest& request);

// The pickupable classes that scenes of kind `kind` draw from (ALFRED's per-kind lists).
const std::vector<ObjectClass>& PickupableClasses(RoomKind kind);

// True if the generator spawns objects on or in receptacles of class `cls`
// (stove burners, toasters and coffee machines take only their own classes).
bool IsSpawnReceptacle(ObjectClass cls);

}  // namespace embert::sim::procgen

#endif  // EMBERT_SIM_PROCGEN_SCENE_GENERATOR_H_
