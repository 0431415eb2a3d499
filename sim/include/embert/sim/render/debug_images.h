// Pictures for people: the rendered views, the instance map in false colour,
// detections with their (debug) class labels and a top-down map of the room.
#ifndef EMBERT_SIM_RENDER_DEBUG_IMAGES_H_
#define EMBERT_SIM_RENDER_DEBUG_IMAGES_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "embert/sim/render/perception.h"
#include "embert/sim/render/renderer.h"
#include "embert/sim/render/world_scene.h"
#include "embert/sim/world.h"

namespace embert::sim::render {

// An 8-bit RGB image, rows top to bottom.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgb;  // [height, width, 3]
};

// The view's RGB pixels.
Image ViewImage(const RenderedView& view);
// Each handle in a stable colour of its own, 0 black.
Image InstanceFalseColour(const RenderedView& view);
// The view, scaled by `scale`, with each detection's box and its label class
// (a debug label, never a model input).
Image DetectionOverlay(const RenderedView& view, const std::vector<Detection>& detections, int scale = 2);
// The room seen from above: walls, reachable cells, object footprints with
// class names, the agent and its path (`path` in visiting order).
Image TopDownMap(const World& world, const RoomGeometry& room, const std::vector<GridCell>& reachable,
                 const std::vector<AgentPose>& path, int pixels_per_metre = 120);
// Images side by side with a gap.
Image HorizontalStrip(const std::vector<Image>& images, int gap = 4);

// Writes a PNG; the error names the path.
absl::Status WritePng(const std::string& path, const Image& image);

}  // namespace embert::sim::render

#endif  // EMBERT_SIM_RENDER_DEBUG_IMAGES_H_
