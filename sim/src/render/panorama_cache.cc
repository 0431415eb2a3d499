#include "embert/sim/render/panorama_cache.h"

#include <bit>
#include <chrono>
#include <cstdint>
#include <utility>

namespace embert::sim::render {
namespace {

// bit equality: -0 and 0 differ, a NaN equals itself, so "same" means "same pixels"
bool Same(float a, float b) { return std::bit_cast<uint32_t>(a) == std::bit_cast<uint32_t>(b); }

bool Same(const std::array<float, 3>& a, const std::array<float, 3>& b) {
  return Same(a[0], b[0]) && Same(a[1], b[1]) && Same(a[2], b[2]);
}

bool SameInstance(const RenderInstance& a, const RenderInstance& b) {
  return a.handle == b.handle && a.visible == b.visible && a.camera_attached == b.camera_attached &&
         Same(a.center, b.center) && Same(a.extents, b.extents) && Same(a.yaw_deg, b.yaw_deg) &&
         Same(a.open_fraction, b.open_fraction) && a.class_name == b.class_name;
}

}  // namespace

bool SameScene(const RenderScene& a, const RenderScene& b) {
  if (a.instances.size() != b.instances.size()) return false;
  for (size_t i = 0; i < a.instances.size(); ++i) {
    if (!SameInstance(a.instances[i], b.instances[i])) return false;
  }
  return true;
}

bool SameCamera(const CameraPose& a, const CameraPose& b) {
  return Same(a.x, b.x) && Same(a.y, b.y) && Same(a.z, b.z) && Same(a.yaw_deg, b.yaw_deg) &&
         Same(a.horizon_deg, b.horizon_deg);
}

void PanoramaCache::Reuse(bool same_scene, const CameraPose& camera,
                          std::array<bool, kPanoramaViews>* render) {
  // moving views moves their buffers: nothing is copied
  std::array<PanoramaView, kPanoramaViews> last = std::move(panorama_.views);
  std::array<int, kPanoramaViews> last_max = kept_max_;
  std::array<bool, kPanoramaViews> taken{};
  reused_ = 0;
  for (int v = 0; v < kPanoramaViews; ++v) {
    (*render)[v] = true;
    if (!same_scene) continue;
    const CameraPose want = ViewCamera(camera, v);
    for (int u = 0; u < kPanoramaViews; ++u) {
      if (taken[u] || !SameCamera(last[u].camera, want)) continue;
      panorama_.views[v] = std::move(last[u]);
      kept_max_[v] = last_max[u];
      taken[u] = true;
      (*render)[v] = false;
      ++reused_;
      break;
    }
  }
  // views rendered afresh draw into the buffers no longer needed
  int next = 0;
  for (int v = 0; v < kPanoramaViews; ++v) {
    if (!(*render)[v]) continue;
    while (taken[next]) ++next;
    panorama_.views[v] = std::move(last[next]);
    taken[next] = true;
    kept_max_[v] = kViewMaxDetections[v];
  }
}

absl::Status PanoramaCache::TopUp(Perception& perception, const RenderScene& scene) {
  for (int v = 0; v < kPanoramaViews; ++v) {
    PanoramaView& view = panorama_.views[v];
    view.yaw_offset_deg = kViewYawOffsetsDeg[v];
    const int want = kViewMaxDetections[v];
    const int kept = kept_max_[v];
    kept_max_[v] = want;
    // detections come largest first: fewer is a prefix, more is known unless the list was cut
    if (want <= kept || static_cast<int>(view.detections.size()) < kept) {
      if (static_cast<int>(view.detections.size()) > want) view.detections.resize(static_cast<size_t>(want));
      continue;
    }
    const auto t0 = std::chrono::steady_clock::now();
    if (absl::Status s = perception.Detect(view.frame, want, &view.detections); !s.ok()) return s;
    panorama_.perception_seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    LabelDetections(scene, &view.detections);
  }
  return absl::OkStatus();
}

absl::Status PanoramaCache::Update(Renderer& renderer, Perception& perception, const RenderScene& scene,
                                   const CameraPose& camera) {
  const bool same_scene = valid_ && SameScene(scene, scene_);
  valid_ = false;  // until every view is in place
  std::array<bool, kPanoramaViews> render{};
  Reuse(same_scene, camera, &render);
  panorama_.render_seconds = 0;
  panorama_.perception_seconds = 0;
  for (int v = 0; v < kPanoramaViews; ++v) {
    if (!render[v]) continue;
    if (absl::Status s = RenderPanoramaView(renderer, perception, scene, camera, v, &panorama_); !s.ok()) {
      return s;
    }
  }
  if (absl::Status s = TopUp(perception, scene); !s.ok()) return s;
  scene_ = scene;
  valid_ = true;
  return absl::OkStatus();
}

}  // namespace embert::sim::render
