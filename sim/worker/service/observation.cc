#include "service/observation.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "embert/panorama/panorama.h"
#include "opencv2/imgcodecs.hpp"
#include "opencv2/imgproc.hpp"

namespace embert::sim_worker {
namespace {

void FillDetection(const sim::render::Detection& d, bool labels, const sim::World& world,
                   v1::Detection* out) {
  // perception boxes are inclusive pixel indices
  panorama::WireBoxFromPixels(d.box[0], d.box[1], d.box[2], d.box[3], out->mutable_box());
  out->set_score(d.score);
  auto* rle = out->mutable_mask()->mutable_rle();
  rle->Reserve(static_cast<int>(2 * d.mask.size()));
  for (const sim::MaskRun& r : d.mask) {
    rle->Add(static_cast<uint32_t>(r.start));
    rle->Add(static_cast<uint32_t>(r.length));
  }
  out->mutable_features()->Add(d.features.begin(), d.features.end());
  if (labels) {
    out->mutable_label()->set_object_class(d.label_class);
    if (const sim::Object* o = world.Get(d.label_handle)) out->mutable_label()->set_object_id(o->id);
  }
}

}  // namespace

std::string EncodePng(const uint8_t* rgb, int width, int height) {
  cv::Mat img(height, width, CV_8UC3, const_cast<uint8_t*>(rgb));
  cv::Mat bgr;
  cv::cvtColor(img, bgr, cv::COLOR_RGB2BGR);
  std::vector<uint8_t> png;
  cv::imencode(".png", bgr, png);
  return std::string(png.begin(), png.end());
}

void PanoramaToWire(const sim::render::Panorama& panorama, const sim::World& world,
                    const ObserveOptions& options, v1::Panorama* out) {
  out->Clear();
  out->set_agent_yaw_deg(static_cast<float>(world.agent().yaw));
  out->set_camera_horizon_deg(static_cast<float>(world.agent().horizon));
  const sim::render::RenderedView& front = panorama.views[0].frame;
  out->set_width(static_cast<uint32_t>(front.width));
  out->set_height(static_cast<uint32_t>(front.height));
  for (const sim::render::PanoramaView& v : panorama.views) {
    v1::PanoramaView* view = out->add_views();
    for (const sim::render::Detection& d : v.detections) {
      FillDetection(d, options.labels, world, view->add_detections());
    }
    if (options.frames) view->set_png(EncodePng(v.frame.rgb.data(), v.frame.width, v.frame.height));
  }
}

absl::Status Observe(Episode& episode, RenderSlot& slot, const ObserveOptions& options,
                     v1::Observation* out) {
  const sim::World& world = episode.world();
  sim::render::BuildRenderScene(world, episode.room(), &slot.scene);
  const sim::render::CameraPose camera = sim::render::CameraOf(world);
  absl::Status s = episode.panorama().Update(*slot.renderer, *slot.perception, slot.scene, camera);
  if (!s.ok()) return s;
  const sim::render::Panorama& panorama = episode.panorama().panorama();
  episode.front_instances() = panorama.views[0].frame.instances;

  PanoramaToWire(panorama, world, options, out->mutable_panorama());
  v1::AgentState* agent = out->mutable_agent();
  agent->set_x(static_cast<float>(world.agent().cell.gx * sim::kGridSize));
  agent->set_z(static_cast<float>(world.agent().cell.gz * sim::kGridSize));
  agent->set_yaw_deg(world.agent().yaw);
  agent->set_horizon_deg(world.agent().horizon);
  if (const sim::Object* held = world.Get(world.held())) {
    agent->set_held_object_id(held->id);
    agent->set_held_object_class(sim::ClassName(held->cls));
  }
  out->set_step(static_cast<uint32_t>(episode.steps()));
  out->set_failures(static_cast<uint32_t>(episode.failures()));
  if (options.frames) out->set_top_down_png(TopDownPng(episode));
  return absl::OkStatus();
}

std::string TopDownPng(const Episode& episode) {
  const sim::World& world = episode.world();
  const sim::render::RoomGeometry& room = episode.room();
  constexpr int kSize = 300;
  const double span = std::max({room.max_x - room.min_x, room.max_z - room.min_z, 1.0f});
  const double scale = (kSize - 20) / span;
  // world (x, z) -> image (column, row), +z up the image
  auto px = [&](double x, double z) {
    return cv::Point(static_cast<int>(10 + (x - room.min_x) * scale),
                     static_cast<int>(kSize - 10 - (z - room.min_z) * scale));
  };
  cv::Mat img(kSize, kSize, CV_8UC3, cv::Scalar(40, 40, 40));
  const double half = sim::kGridSize / 2;
  for (const sim::GridCell& c : episode.task().scene.reachable) {
    const double x = c.gx * sim::kGridSize, z = c.gz * sim::kGridSize;
    cv::rectangle(img, px(x - half, z - half), px(x + half, z + half), cv::Scalar(170, 170, 170), cv::FILLED);
  }
  for (const sim::Object& o : world.objects()) {
    if (o.removed || o.held || o.Is(sim::kStructure)) continue;
    const bool recep = o.Is(sim::kReceptacle) && !o.Is(sim::kPickupable);
    cv::Scalar colour = recep ? cv::Scalar(120, 80, 50) : cv::Scalar(40, 160, 230);
    cv::rectangle(img, px(o.center.x - o.extents.x / 2, o.center.z - o.extents.z / 2),
                  px(o.center.x + o.extents.x / 2, o.center.z + o.extents.z / 2), colour,
                  recep ? 1 : cv::FILLED);
  }
  const std::vector<sim::GridCell>& path = episode.path();
  for (size_t i = 1; i < path.size(); ++i) {
    cv::line(img, px(path[i - 1].gx * sim::kGridSize, path[i - 1].gz * sim::kGridSize),
             px(path[i].gx * sim::kGridSize, path[i].gz * sim::kGridSize), cv::Scalar(60, 200, 60), 2);
  }
  const sim::AgentPose& a = world.agent();
  const double ax = a.cell.gx * sim::kGridSize, az = a.cell.gz * sim::kGridSize;
  const double yaw = a.yaw * 3.14159265358979323846 / 180.0;
  cv::circle(img, px(ax, az), 5, cv::Scalar(30, 30, 220), cv::FILLED);
  cv::arrowedLine(img, px(ax, az), px(ax + 0.4 * std::sin(yaw), az + 0.4 * std::cos(yaw)),
                  cv::Scalar(30, 30, 220), 2, cv::LINE_8, 0, 0.4);
  std::vector<uint8_t> png;
  cv::imencode(".png", img, png);
  return std::string(png.begin(), png.end());
}

}  // namespace embert::sim_worker
