// SceneSpec: the definition of a scene from which a World is built (Box2D
// style: a plain struct with defaults and a Validate()). ALFRED import and the
// procedural generator both produce one; nothing here is ALFRED-specific.
#ifndef EMBERT_SIM_SCENE_SPEC_H_
#define EMBERT_SIM_SCENE_SPEC_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "embert/sim/object_class.h"

namespace embert::sim {

// Grid and camera constants of ALFRED (DESIGN §4).
inline constexpr double kGridSize = 0.25;           // metres per grid step
inline constexpr int kHorizonMin = -30;             // degrees, looking up
inline constexpr int kHorizonMax = 60;              // degrees, looking down
inline constexpr int kHorizonStep = 15;             // degrees per LookUp/LookDown
inline constexpr double kFieldOfViewDeg = 90.0;     // horizontal and vertical
inline constexpr double kVisibilityDistance = 1.5;  // metres, camera to object

// World coordinates are THOR's: x right, y up, z forward; metres.
struct Vec3 {
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
};

// A cell of the 0.25 m grid: world (x, z) = (gx, gz) * kGridSize.
struct GridCell {
  int gx = 0;
  int gz = 0;
  friend bool operator==(const GridCell& a, const GridCell& b) { return a.gx == b.gx && a.gz == b.gz; }
};

// The agent's pose. yaw is 0, 90, 180 or 270 degrees (0 faces +z, 90 faces +x);
// horizon is a multiple of 15 in [-30, 60], positive looks down.
struct AgentPose {
  GridCell cell;
  int yaw = 0;
  int horizon = 30;
  friend bool operator==(const AgentPose& a, const AgentPose& b) {
    return a.cell == b.cell && a.yaw == b.yaw && a.horizon == b.horizon;
  }
};

// One object instance of a scene.
struct ObjectSpec {
  ObjectClass cls = ObjectClass::kNone;
  std::string id;         // unique within the scene ("Apple|-00.14|+00.96|+02.93")
  Vec3 center;            // centre of its axis-aligned box
  Vec3 extents;           // full size; all zero = the class's typical extents
  double yaw = 0.0;       // degrees about y (rendering only; boxes stay axis-aligned)
  std::string parent_id;  // receptacle it starts in or on; "" = none (floor, fixed)
  bool open = false;      // openable classes only
  bool toggled = false;   // toggleable classes only
  bool dirty = false;     // cleanable classes only: starts soiled
};

// A complete scene: free space, objects and the agent's start.
struct SceneSpec {
  std::string name;                 // e.g. "FloorPlan26"
  std::vector<GridCell> reachable;  // cells the agent may stand on; all others are blocked
  std::vector<ObjectSpec> objects;  // parents must be listed (any order)
  AgentPose agent;                  // start pose; its cell must be reachable
  double camera_height = 1.576;     // world y of the camera (THOR: agent y + 0.675)
  double room_temperature = 20.0;   // degrees C; every object starts at it

  // InvalidArgument naming the first offending field: empty or duplicate ids,
  // kNone classes, negative extents, unknown or cyclic parents, parents that
  // are not receptacles, open/toggled on classes without the property, a start
  // cell that is not reachable, a yaw or horizon off the grid.
  absl::Status Validate() const;
};

}  // namespace embert::sim

#endif  // EMBERT_SIM_SCENE_SPEC_H_
