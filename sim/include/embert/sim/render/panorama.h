// The panorama EmBERT sees at every step (DESIGN §5.3): front view at the
// current horizon, then right, back and left, each 90 deg further clockwise,
// all at the same horizon. Rendering the side views moves nothing.
#ifndef EMBERT_SIM_RENDER_PANORAMA_H_
#define EMBERT_SIM_RENDER_PANORAMA_H_

#include <array>
#include <vector>

#include "absl/status/status.h"
#include "embert/sim/render/perception.h"
#include "embert/sim/render/render_scene.h"
#include "embert/sim/render/renderer.h"

namespace embert::sim::render {

inline constexpr int kPanoramaViews = 4;
inline constexpr float kViewYawOffsetsDeg[kPanoramaViews] = {0, 90, 180, 270};
inline constexpr int kViewMaxDetections[kPanoramaViews] = {kMaxFrontDetections, kMaxSideDetections,
                                                           kMaxSideDetections, kMaxSideDetections};

struct PanoramaView {
  float yaw_offset_deg = 0;
  CameraPose camera;
  RenderedView frame;
  std::vector<Detection> detections;  // largest first; 36 front, 18 per side at most
};

struct Panorama {
  std::array<PanoramaView, kPanoramaViews> views;
  // seconds the last RenderPanorama spent rendering and perceiving, all views together
  double render_seconds = 0;
  double perception_seconds = 0;
};

// Renders and perceives the four views around `camera` into *out, reusing its
// buffers, and times both; detections get their label_class from `scene`. `scene` and
// `camera` are not changed.
absl::Status RenderPanorama(Renderer& renderer, Perception& perception, const RenderScene& scene,
                            const CameraPose& camera, Panorama* out);

// The camera of view `v` (0..3) of the panorama around `camera`.
CameraPose ViewCamera(const CameraPose& camera, int v);

// Renders and perceives view `v` of the panorama around `camera` into *view
// (at most kViewMaxDetections[v] detections, labelled from `scene`) and adds
// the seconds spent to out->render_seconds and out->perception_seconds.
absl::Status RenderPanoramaView(Renderer& renderer, Perception& perception, const RenderScene& scene,
                                const CameraPose& camera, int v, Panorama* out);

// Sets each detection's label_class to the class of its instance in `scene`.
void LabelDetections(const RenderScene& scene, std::vector<Detection>* detections);

}  // namespace embert::sim::render

#endif  // EMBERT_SIM_RENDER_PANORAMA_H_
