// What the renderer draws: a flat list of instances and a camera pose, so the
// renderer does not depend on the world's internals. Coordinates follow
// ALFRED/AI2-THOR: metres, y up, yaw 0 faces +z, yaw 90 faces +x (clockwise
// seen from above), positive horizon looks down.
#ifndef EMBERT_SIM_RENDER_RENDER_SCENE_H_
#define EMBERT_SIM_RENDER_RENDER_SCENE_H_

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace embert::sim::render {

inline constexpr int kFrameWidth = 300;
inline constexpr int kFrameHeight = 300;
inline constexpr float kHorizontalFovDeg = 90.0f;

// One drawable object. The class mesh spans the unit cube [-0.5, 0.5]^3 with
// its front towards local +z; it is scaled by `extents`, turned by `yaw_deg`
// about +y and moved to `center`.
struct RenderInstance {
  uint32_t handle = 0;     // written to the instance buffer; 0 = none (room shell)
  std::string class_name;  // selects the class mesh, e.g. "Fridge"
  std::array<float, 3> center = {0, 0, 0};
  std::array<float, 3> extents = {1, 1, 1};  // full size along local x, y, z
  float yaw_deg = 0;
  float open_fraction = 0;  // 0 closed .. 1 open: door 0..90 deg, drawer slides out
  bool visible = true;
  // the pose is in the camera frame (x right, y up, z forward): held objects
  bool camera_attached = false;
};

struct RenderScene {
  std::vector<RenderInstance> instances;
};

// The eye of the agent.
struct CameraPose {
  float x = 0, y = 1.5f, z = 0;  // eye position
  float yaw_deg = 0;
  float horizon_deg = 0;  // positive looks down
};

}  // namespace embert::sim::render

#endif  // EMBERT_SIM_RENDER_RENDER_SCENE_H_
