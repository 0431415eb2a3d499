#include "embert/sim/render/panorama.h"

#include <cmath>

namespace embert::sim::render {

absl::Status RenderPanorama(Renderer& renderer, Perception& perception, const RenderScene& scene,
                            const CameraPose& camera, Panorama* out) {
  for (int v = 0; v < kPanoramaViews; ++v) {
    PanoramaView& view = out->views[v];
    view.yaw_offset_deg = kViewYawOffsetsDeg[v];
    view.camera = camera;
    view.camera.yaw_deg = std::fmod(camera.yaw_deg + kViewYawOffsetsDeg[v], 360.0f);
    absl::Status s = renderer.Render(scene, view.camera, &view.frame);
    if (!s.ok()) return s;
    s = perception.Detect(view.frame, kViewMaxDetections[v], &view.detections);
    if (!s.ok()) return s;
    // labels: the true class of each detected handle, for targets and debugging
    for (Detection& d : view.detections) {
      for (const RenderInstance& inst : scene.instances) {
        if (inst.handle == d.label_handle) {
          d.label_class = inst.class_name;
          break;
        }
      }
    }
  }
  return absl::OkStatus();
}

}  // namespace embert::sim::render
