#include "embert/sim/render/debug_images.h"

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "embert/sim/render/class_mesh.h"

namespace embert::sim::render {
namespace {

cv::Mat AsMat(Image& image) { return cv::Mat(image.height, image.width, CV_8UC3, image.rgb.data()); }

Image FromMat(const cv::Mat& m) {
  Image out;
  out.width = m.cols;
  out.height = m.rows;
  out.rgb.assign(m.data, m.data + static_cast<size_t>(m.cols) * m.rows * 3);
  if (!m.isContinuous()) {
    for (int y = 0; y < m.rows; ++y) {
      std::copy(m.ptr<uint8_t>(y), m.ptr<uint8_t>(y) + m.cols * 3,
                out.rgb.begin() + static_cast<ptrdiff_t>(y) * m.cols * 3);
    }
  }
  return out;
}

// a bright, stable colour per handle (golden-ratio hue steps)
cv::Scalar HandleColour(uint32_t h) {
  const float hue = std::fmod(static_cast<float>(h) * 0.618034f, 1.0f) * 180.0f;
  const float sat = 150.0f + static_cast<float>((h * 37) % 105);
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(hue, sat, 230)), rgb;
  cv::cvtColor(hsv, rgb, cv::COLOR_HSV2RGB);
  const cv::Vec3b c = rgb.at<cv::Vec3b>(0, 0);
  return cv::Scalar(c[0], c[1], c[2]);
}

// text with a dark outline so it reads on any background
void Label(cv::Mat& m, const std::string& text, cv::Point at, double scale, cv::Scalar colour) {
  cv::putText(m, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(m, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv::LINE_AA);
}

}  // namespace

Image ViewImage(const RenderedView& view) {
  Image out;
  out.width = view.width;
  out.height = view.height;
  out.rgb = view.rgb;
  return out;
}

Image InstanceFalseColour(const RenderedView& view) {
  Image out;
  out.width = view.width;
  out.height = view.height;
  out.rgb.assign(static_cast<size_t>(view.width) * view.height * 3, 0);
  uint32_t last = 0;
  cv::Scalar colour(0, 0, 0);
  for (size_t p = 0; p < view.instances.handles.size(); ++p) {
    const uint32_t h = view.instances.handles[p];
    if (h == 0) continue;
    if (h != last) {
      colour = HandleColour(h);
      last = h;
    }
    for (int c = 0; c < 3; ++c) out.rgb[3 * p + c] = static_cast<uint8_t>(colour[c]);
  }
  return out;
}

Image DetectionOverlay(const RenderedView& view, const std::vector<Detection>& detections, int scale) {
  Image base = ViewImage(view);
  cv::Mat big;
  cv::resize(AsMat(base), big, cv::Size(), scale, scale, cv::INTER_NEAREST);
  // largest first, so small labels end up on top
  for (const Detection& d : detections) {
    const cv::Scalar colour = HandleColour(d.label_handle);
    cv::rectangle(big, cv::Point(d.box[0] * scale, d.box[1] * scale),
                  cv::Point((d.box[2] + 1) * scale - 1, (d.box[3] + 1) * scale - 1), colour, 2);
    const std::string text = d.label_class.empty() ? absl::StrCat("#", d.label_handle) : d.label_class;
    const int ty = std::max(12, d.box[1] * scale + 14);
    Label(big, text, cv::Point(d.box[0] * scale + 3, ty), 0.42, colour);
  }
  return FromMat(big);
}

Image TopDownMap(const World& world, const RoomGeometry& room, const std::vector<GridCell>& reachable,
                 const std::vector<AgentPose>& path, int ppm) {
  const float margin = 0.4f;
  const float x0 = room.min_x - margin, z0 = room.min_z - margin;
  const int w = static_cast<int>((room.max_x - room.min_x + 2 * margin) * ppm);
  const int h = static_cast<int>((room.max_z - room.min_z + 2 * margin) * ppm);
  cv::Mat m(std::max(h, 16), std::max(w, 16), CV_8UC3, cv::Scalar(40, 40, 40));
  // +x right, +z up (as ALFRED's top view)
  auto px = [&](double x, double z) {
    return cv::Point(static_cast<int>((x - x0) * ppm), m.rows - 1 - static_cast<int>((z - z0) * ppm));
  };
  cv::rectangle(m, px(room.min_x, room.min_z), px(room.max_x, room.max_z), cv::Scalar(205, 200, 190),
                cv::FILLED);
  const double half = kGridSize / 2;
  for (const GridCell& c : reachable) {
    const double x = c.gx * kGridSize, z = c.gz * kGridSize;
    cv::rectangle(m, px(x - half + 0.01, z - half + 0.01), px(x + half - 0.01, z + half - 0.01),
                  cv::Scalar(235, 235, 225), cv::FILLED);
  }
  // furniture first, small objects on top
  std::vector<const Object*> order;
  for (const Object& o : world.objects()) {
    if (!o.removed && !o.held) order.push_back(&o);
  }
  std::stable_sort(order.begin(), order.end(), [](const Object* a, const Object* b) {
    return a->extents.x * a->extents.z > b->extents.x * b->extents.z;
  });
  for (const Object* o : order) {
    const ClassMesh mesh = BuildClassMesh(ClassName(o->cls), static_cast<int>(o->cls) - 1);
    const auto& c = mesh.parts.front().color;
    const cv::Scalar colour(c[0] * 255, c[1] * 255, c[2] * 255);
    const cv::Point a = px(o->center.x - o->extents.x / 2, o->center.z - o->extents.z / 2);
    const cv::Point b = px(o->center.x + o->extents.x / 2, o->center.z + o->extents.z / 2);
    cv::rectangle(m, a, b, colour, cv::FILLED);
    cv::rectangle(m, a, b, cv::Scalar(60, 60, 60), 1);
  }
  for (const Object* o : order) {
    if (o->extents.x * o->extents.z < 0.02 && !o->Is(kPickupable)) continue;
    const cv::Point p = px(o->center.x, o->center.z);
    Label(m, ClassName(o->cls), cv::Point(p.x - 10, p.y + 4), 0.33, cv::Scalar(255, 255, 255));
  }
  for (size_t i = 1; i < path.size(); ++i) {
    cv::line(m, px(path[i - 1].cell.gx * kGridSize, path[i - 1].cell.gz * kGridSize),
             px(path[i].cell.gx * kGridSize, path[i].cell.gz * kGridSize), cv::Scalar(30, 120, 255), 3,
             cv::LINE_AA);
  }
  // the agent: a disc with its heading
  const AgentPose& a = world.agent();
  const double ax = a.cell.gx * kGridSize, az = a.cell.gz * kGridSize;
  const double t = a.yaw * 3.14159265358979323846 / 180.0;
  cv::circle(m, px(ax, az), ppm / 8, cv::Scalar(220, 30, 30), cv::FILLED, cv::LINE_AA);
  cv::arrowedLine(m, px(ax, az), px(ax + 0.35 * std::sin(t), az + 0.35 * std::cos(t)),
                  cv::Scalar(220, 30, 30), 3, cv::LINE_AA, 0, 0.35);
  if (world.held() != kNoObject) {
    Label(m, absl::StrCat("holding ", ClassName(world.Get(world.held())->cls)), cv::Point(8, 18), 0.5,
          cv::Scalar(255, 230, 120));
  }
  return FromMat(m);
}

Image HorizontalStrip(const std::vector<Image>& images, int gap) {
  int w = 0, h = 0;
  for (const Image& im : images) {
    w += im.width + gap;
    h = std::max(h, im.height);
  }
  cv::Mat strip(std::max(h, 1), std::max(w - gap, 1), CV_8UC3, cv::Scalar(255, 255, 255));
  int x = 0;
  for (Image im : images) {
    AsMat(im).copyTo(strip(cv::Rect(x, 0, im.width, im.height)));
    x += im.width + gap;
  }
  return FromMat(strip);
}

absl::Status WritePng(const std::string& path, const Image& image) {
  Image copy = image;
  cv::Mat bgr;
  cv::cvtColor(AsMat(copy), bgr, cv::COLOR_RGB2BGR);
  bool ok = false;
  try {
    ok = cv::imwrite(path, bgr);
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("write ", path, ": ", e.what()));
  }
  if (!ok) return absl::InternalError(absl::StrCat("write ", path, ": imwrite failed"));
  return absl::OkStatus();
}

}  // namespace embert::sim::render
