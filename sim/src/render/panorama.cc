#include "embert/sim/render/panorama.h"

#include <chrono>
#include <cmath>

namespace embert::sim::render {

CameraPose ViewCamera(const CameraPose& camera, int v) {
  CameraPose c = camera;
  c.yaw_deg = std::fmod(camera.yaw_deg + kViewYawOffsetsDeg[v], 360.0f);
  return c;
}

void LabelDetections(const RenderScene& scene, std::vector<Detection>* detections) {
  // labels: the true class of each detected handle, for targets and debugging
  for (Detection& d : *detections) {
    for (const RenderInstance& inst : scene.instances) {
      if (inst.handle == d.label_handle) {
        d.label_class = inst.class_name;
        break;
      }
    }
  }
}

absl::Status RenderPanoramaView(Renderer& renderer, Perception& perception, const RenderScene& scene,
                                const CameraPose& camera, int v, Panorama* out) {
  using Clock = std::chrono::steady_clock;
  auto seconds = [](Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
  };
  PanoramaView& view = out->views[v];
  view.yaw_offset_deg = kViewYawOffsetsDeg[v];
  view.camera = ViewCamera(camera, v);
  const Clock::time_point t0 = Clock::now();
  absl::Status s = renderer.Render(scene, view.camera, &view.frame);
  if (!s.ok()) return s;
  const Clock::time_point t1 = Clock::now();
  s = perception.Detect(view.frame, kViewMaxDetections[v], &view.detections);
  if (!s.ok()) return s;
  out->render_seconds += seconds(t0, t1);
  out->perception_seconds += seconds(t1, Clock::now());
  LabelDetections(scene, &view.detections);
  return absl::OkStatus();
}

absl::Status RenderPanorama(Renderer& renderer, Perception& perception, const RenderScene& scene,
                            const CameraPose& camera, Panorama* out) {
  out->render_seconds = 0;
  out->perception_seconds = 0;
  for (int v = 0; v < kPanoramaViews; ++v) {
    if (absl::Status s = RenderPanoramaView(renderer, perception, scene, camera, v, out); !s.ok()) return s;
  }
  return absl::OkStatus();
}

}  // namespace embert::sim::render
