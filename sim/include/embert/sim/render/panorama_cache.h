// An episode's last panorama, kept so that the next one reuses the views that
// cannot have changed. A view is a pure function of the scene and its camera:
// when the scene is the same instance for instance, bit for bit, a view whose
// camera is bit-identical to one of the last panorama's is that view again
// (after a 90 deg turn the four views are the last four in another order; a
// failed action leaves all four as they were). Its render and perception are
// skipped; the result equals what RenderPanorama would give.
// Holds one Panorama (four frames, about 2.5 MB at 300x300). Not thread-safe.
#ifndef EMBERT_SIM_RENDER_PANORAMA_CACHE_H_
#define EMBERT_SIM_RENDER_PANORAMA_CACHE_H_

#include <array>

#include "absl/status/status.h"
#include "embert/sim/render/panorama.h"
#include "embert/sim/render/render_scene.h"

namespace embert::sim::render {

// true when both scenes hold the same instances in the same order, with
// bit-identical poses (so the renderer draws the same pixels)
bool SameScene(const RenderScene& a, const RenderScene& b);
bool SameCamera(const CameraPose& a, const CameraPose& b);

class PanoramaCache {
 public:
  // The panorama of `scene` from `camera` into panorama(), as RenderPanorama
  // would render it, reusing the last panorama's views where scene and view
  // camera are unchanged. On error the cache is emptied.
  absl::Status Update(Renderer& renderer, Perception& perception, const RenderScene& scene,
                      const CameraPose& camera);

  // The latest panorama; its render_seconds and perception_seconds cover the
  // work Update did, reused_views() says how many views it took over.
  const Panorama& panorama() const { return panorama_; }
  int reused_views() const { return reused_; }

  // Forgets the last panorama: the next Update renders every view.
  void Clear() { valid_ = false; }

 private:
  // moves the last views that the new cameras see again into place; the
  // others get the remaining buffers and are marked in *render
  void Reuse(bool same_scene, const CameraPose& camera, std::array<bool, kPanoramaViews>* render);
  // perception again where a view needs more detections than it kept
  absl::Status TopUp(Perception& perception, const RenderScene& scene);

  Panorama panorama_;
  RenderScene scene_;
  std::array<int, kPanoramaViews> kept_max_{};  // the max_detections each view was perceived with
  bool valid_ = false;
  int reused_ = 0;
};

}  // namespace embert::sim::render

#endif  // EMBERT_SIM_RENDER_PANORAMA_CACHE_H_
