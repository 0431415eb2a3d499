#include "embert/client/random_panorama.h"

#include <algorithm>

namespace embert::client {

PanoramaShape ShapeFromModelInfo(const v1::ModelInfo& info) {
  PanoramaShape s;
  s.feature_dim = static_cast<int>(info.visual_feature_dim());
  for (int v = 0; v < 4 && v < info.objects_per_view_size(); ++v) {
    s.max_per_view[v] = static_cast<int>(info.objects_per_view(v));
  }
  s.width = static_cast<int>(info.image_width());
  s.height = static_cast<int>(info.image_height());
  return s;
}

v1::Panorama RandomPanorama(const PanoramaShape& shape, std::mt19937_64& rng, bool full) {
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  v1::Panorama p;
  p.set_width(static_cast<uint32_t>(shape.width));
  p.set_height(static_cast<uint32_t>(shape.height));
  p.set_agent_yaw_deg(90.0f * static_cast<float>(rng() % 4));
  p.set_camera_horizon_deg(-30.0f + 15.0f * static_cast<float>(rng() % 7));
  const float w = static_cast<float>(shape.width);
  const float h = static_cast<float>(shape.height);
  for (int v = 0; v < 4; ++v) {
    v1::PanoramaView* view = p.add_views();
    int max = shape.max_per_view[v];
    int n = full || max == 0 ? max : 1 + static_cast<int>(rng() % static_cast<uint64_t>(max));
    for (int d = 0; d < n; ++d) {
      v1::Detection* det = view->add_detections();
      float xa = unit(rng) * w, xb = unit(rng) * w, ya = unit(rng) * h, yb = unit(rng) * h;
      v1::Box* b = det->mutable_box();
      b->set_x1(std::min(xa, xb));
      b->set_x2(std::max(xa, xb));
      b->set_y1(std::min(ya, yb));
      b->set_y2(std::max(ya, yb));
      det->set_score(unit(rng));
      auto* f = det->mutable_features();
      f->Resize(shape.feature_dim, 0.0f);
      for (int i = 0; i < shape.feature_dim; ++i) f->Set(i, unit(rng));
      // one run covering the box's top row
      uint32_t start = static_cast<uint32_t>(b->y1()) * static_cast<uint32_t>(shape.width) +
                       static_cast<uint32_t>(b->x1());
      uint32_t length = std::max<uint32_t>(1, static_cast<uint32_t>(b->x2() - b->x1()));
      uint32_t pixels = static_cast<uint32_t>(shape.width * shape.height);
      if (start >= pixels) start = pixels - 1;
      length = std::min(length, pixels - start);
      det->mutable_mask()->add_rle(start);
      det->mutable_mask()->add_rle(length);
    }
  }
  return p;
}

}  // namespace embert::client
