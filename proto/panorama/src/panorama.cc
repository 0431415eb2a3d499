#include "embert/panorama/panorama.h"

namespace embert::panorama {

void WireBoxFromPixels(int x1, int y1, int x2, int y2, v1::Box* out) {
  // inclusive pixel indices -> pixel edges: the box ends after its last pixel
  out->set_x1(static_cast<float>(x1));
  out->set_y1(static_cast<float>(y1));
  out->set_x2(static_cast<float>(x2 + 1));
  out->set_y2(static_cast<float>(y2 + 1));
}

std::array<int, 4> PixelsFromWireBox(const v1::Box& box) {
  return {static_cast<int>(box.x1()), static_cast<int>(box.y1()), static_cast<int>(box.x2()) - 1,
          static_cast<int>(box.y2()) - 1};
}

void FitPanorama(const std::array<int, model::kNumViews>& objects_per_view, v1::Panorama* panorama) {
  for (int v = 0; v < panorama->views_size() && v < model::kNumViews; ++v) {
    v1::PanoramaView* view = panorama->mutable_views(v);
    view->clear_png();
    auto* dets = view->mutable_detections();
    const int keep = objects_per_view[static_cast<size_t>(v)];
    if (dets->size() > keep) dets->DeleteSubrange(keep, dets->size() - keep);
    for (v1::Detection& d : *dets) d.clear_label();
  }
}

void PanoramaToStepInput(const v1::Panorama& p, PanoramaInput* out) {
  for (int v = 0; v < model::kNumViews; ++v) {
    const v1::PanoramaView& view = p.views(v);
    std::vector<model::DetectionInput>& dets = out->detections[static_cast<size_t>(v)];
    dets.resize(static_cast<size_t>(view.detections_size()));
    for (int d = 0; d < view.detections_size(); ++d) {
      const v1::Detection& src = view.detections(d);
      dets[static_cast<size_t>(d)] = {src.box().x1(), src.box().y1(), src.box().x2(),
                                      src.box().y2(), src.score(),    src.features().data()};
    }
    out->input.views[static_cast<size_t>(v)].detections = dets;
  }
  out->input.agent_yaw_deg = p.agent_yaw_deg();
  out->input.camera_horizon_deg = p.camera_horizon_deg();
}

}  // namespace embert::panorama
