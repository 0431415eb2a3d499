// The adapter from the simulator's World to the renderer's RenderScene, and
// mask interactions resolved against the rendered front view.
#ifndef EMBERT_SIM_RENDER_WORLD_SCENE_H_
#define EMBERT_SIM_RENDER_WORLD_SCENE_H_

#include <unordered_map>
#include <vector>

#include "absl/status/statusor.h"
#include "embert/sim/action.h"
#include "embert/sim/render/render_scene.h"
#include "embert/sim/render/renderer.h"
#include "embert/sim/world.h"

namespace embert::sim::render {

// What does not change during an episode: floor, walls and ceiling around the
// reachable grid and the objects, wall columns over the blocked cells that no
// object explains (so what blocks a move is in view), and the way each
// openable receptacle faces (towards the nearest reachable cell, so its door
// opens into the room).
struct RoomGeometry {
  std::vector<RenderInstance> shell;                 // handle 0: never detected
  std::unordered_map<ObjectHandle, float> facing;    // yaw in degrees, multiples of 90
  float min_x = 0, max_x = 0, min_z = 0, max_z = 0;  // the walls' inner faces
};

// Built once per episode from the world's objects and its reachable cells.
RoomGeometry BuildRoomGeometry(const World& world, const std::vector<GridCell>& reachable);

// Fills *out with the room shell and every object that is not removed:
// contents of closed receptacles invisible, the held object attached to the
// camera in the lower right of the view. Yaws snap to multiples of 90 deg with the extents
// swapped so the rendered box is the world's axis-aligned box.
void BuildRenderScene(const World& world, const RoomGeometry& room, RenderScene* out);

// The agent's eye: grid cell, camera height, yaw and horizon.
CameraPose CameraOf(const World& world);

// Renders the front view of `world` into *front and executes `type` with
// `mask` resolved against that view's instance buffer (DESIGN §4 IoU rule).
absl::StatusOr<ActionResult> ActWithMask(World& world, const RoomGeometry& room, Renderer& renderer,
                                         ActionType type, const PixelMask& mask, RenderedView* front);

}  // namespace embert::sim::render

#endif  // EMBERT_SIM_RENDER_WORLD_SCENE_H_
