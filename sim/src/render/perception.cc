#include "embert/sim/render/perception.h"

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>

#include "absl/strings/str_cat.h"

namespace embert::sim::render {
namespace {

struct InstanceStats {
  ObjectHandle handle = kNoObject;
  int x1 = 0, y1 = 0, x2 = 0, y2 = 0;
  int64_t area = 0;
};

}  // namespace

struct Perception::Scratch {
  std::vector<InstanceStats> stats;
  std::vector<int> order;
  cv::HOGDescriptor hog{cv::Size(32, 32), cv::Size(16, 16), cv::Size(16, 16), cv::Size(8, 8), 8};
  std::vector<float> hog_out;
  cv::Mat mask, grey, hsv, grey32, mask32, occupancy;
};

Perception::Perception() : scratch_(std::make_unique<Scratch>()) {}
Perception::~Perception() = default;

std::vector<MaskRun> HandleRunsInBox(const InstanceMap& instances, ObjectHandle handle,
                                     const std::array<int, 4>& box) {
  std::vector<MaskRun> runs;
  const int w = instances.width;
  for (int y = box[1]; y <= box[3]; ++y) {
    const ObjectHandle* row = instances.handles.data() + static_cast<size_t>(y) * w;
    int x = box[0];
    while (x <= box[2]) {
      if (row[x] != handle) {
        ++x;
        continue;
      }
      int end = x;
      while (end <= box[2] && row[end] == handle) ++end;
      const int64_t start = static_cast<int64_t>(y) * w + x;
      // a run touching the right edge continues on the next row's left edge
      if (!runs.empty() && runs.back().start + runs.back().length == start) {
        runs.back().length += end - x;
      } else {
        runs.push_back({start, end - x});
      }
      x = end;
    }
  }
  return runs;
}

void Perception::ComputeFeatures(const RenderedView& view, ObjectHandle handle, const std::array<int, 4>& box,
                                 int64_t area, float* f) {
  Scratch& s = *scratch_;
  std::fill(f, f + kVisualFeatureDim, 0.0f);
  const int bw = box[2] - box[0] + 1, bh = box[3] - box[1] + 1;
  const cv::Rect roi(box[0], box[1], bw, bh);
  const cv::Mat rgb(view.height, view.width, CV_8UC3, const_cast<uint8_t*>(view.rgb.data()));
  const cv::Mat crop = rgb(roi);
  // the mask over the box: [bh, bw] uint8 0/255
  s.mask.create(bh, bw, CV_8UC1);
  for (int y = 0; y < bh; ++y) {
    const ObjectHandle* src =
        view.instances.handles.data() + static_cast<size_t>(box[1] + y) * view.width + box[0];
    uint8_t* dst = s.mask.ptr<uint8_t>(y);
    for (int x = 0; x < bw; ++x) dst[x] = src[x] == handle ? 255 : 0;
  }
  // colour: hsv histogram plus rgb mean/std under the mask
  cv::cvtColor(crop, s.hsv, cv::COLOR_RGB2HSV);
  double sum[3] = {0, 0, 0}, sq[3] = {0, 0, 0};
  int64_t n = 0;
  for (int y = 0; y < bh; ++y) {
    const uint8_t* m = s.mask.ptr<uint8_t>(y);
    const uint8_t* hsv = s.hsv.ptr<uint8_t>(y);
    const uint8_t* px = crop.ptr<uint8_t>(y);
    for (int x = 0; x < bw; ++x) {
      if (m[x] == 0) continue;
      const int hb = std::min(23, hsv[3 * x] * 24 / 180);
      const int sb = hsv[3 * x + 1] >> 6;
      f[kFeatHsv + hb * 4 + sb] += 1.0f;
      for (int c = 0; c < 3; ++c) {
        sum[c] += px[3 * x + c];
        sq[c] += static_cast<double>(px[3 * x + c]) * px[3 * x + c];
      }
      ++n;
    }
  }
  if (n == 0) return;
  for (int k = 0; k < 96; ++k) f[kFeatHsv + k] /= static_cast<float>(n);
  for (int c = 0; c < 3; ++c) {
    const double mean = sum[c] / static_cast<double>(n);
    const double var = std::max(0.0, sq[c] / static_cast<double>(n) - mean * mean);
    f[kFeatColorStats + c] = static_cast<float>(mean / 255.0);
    f[kFeatColorStats + 3 + c] = static_cast<float>(std::sqrt(var) / 255.0);
  }
  // shape and texture: HOG of the masked grey crop at 32x32
  cv::cvtColor(crop, s.grey, cv::COLOR_RGB2GRAY);
  s.grey.setTo(0, s.mask == 0);
  cv::resize(s.grey, s.grey32, cv::Size(32, 32), 0, 0, cv::INTER_AREA);
  s.hog.compute(s.grey32, s.hog_out);
  for (size_t k = 0; k < s.hog_out.size() && k < 128; ++k) f[kFeatHog + k] = s.hog_out[k];
  const cv::Moments mo = cv::moments(s.mask, true);
  double hu[7];
  cv::HuMoments(mo, hu);
  for (int k = 0; k < 7; ++k) {
    const double mag = std::fabs(hu[k]);
    const double v = mag > 1e-30 ? -std::copysign(1.0, hu[k]) * std::log10(mag) / 30.0 : 0.0;
    f[kFeatHu + k] = static_cast<float>(std::clamp(v, -1.0, 1.0));
  }
  cv::resize(s.mask, s.occupancy, cv::Size(4, 4), 0, 0, cv::INTER_AREA);
  for (int y = 0; y < 4; ++y) {
    for (int x = 0; x < 4; ++x) {
      f[kFeatOccupancy + y * 4 + x] = s.occupancy.at<uint8_t>(y, x) / 255.0f;
    }
  }
  f[kFeatBox + 0] = static_cast<float>(bw) / static_cast<float>(view.width);
  f[kFeatBox + 1] = static_cast<float>(bh) / static_cast<float>(view.height);
  f[kFeatBox + 2] = static_cast<float>(area) / static_cast<float>(bw * bh);
}

absl::Status Perception::Detect(const RenderedView& view, int max_detections, std::vector<Detection>* out) {
  const size_t pixels = static_cast<size_t>(view.width) * view.height;
  if (view.width <= 0 || view.height <= 0 || view.rgb.size() != pixels * 3 ||
      view.instances.handles.size() != pixels || view.instances.width != view.width ||
      view.instances.height != view.height) {
    return absl::InvalidArgumentError(absl::StrCat(
        "view ", view.width, "x", view.height, ": rgb has ", view.rgb.size(), " bytes and instances ",
        view.instances.handles.size(), " entries, expected ", pixels * 3, " and ", pixels));
  }
  if (max_detections < 0) {
    return absl::InvalidArgumentError(absl::StrCat("max_detections ", max_detections, " < 0"));
  }
  Scratch& s = *scratch_;
  s.stats.clear();
  // one pass: box and area per handle; runs of equal handles share a lookup
  const ObjectHandle* h = view.instances.handles.data();
  int last = -1;
  ObjectHandle last_handle = kNoObject;
  for (int y = 0; y < view.height; ++y) {
    for (int x = 0; x < view.width; ++x) {
      const ObjectHandle id = h[static_cast<size_t>(y) * view.width + x];
      if (id == kNoObject) continue;
      if (id != last_handle || last < 0) {
        last = -1;
        for (size_t k = 0; k < s.stats.size(); ++k) {
          if (s.stats[k].handle == id) {
            last = static_cast<int>(k);
            break;
          }
        }
        if (last < 0) {
          s.stats.push_back({id, x, y, x, y, 0});
          last = static_cast<int>(s.stats.size()) - 1;
        }
        last_handle = id;
      }
      InstanceStats& st = s.stats[static_cast<size_t>(last)];
      st.x1 = std::min(st.x1, x);
      st.x2 = std::max(st.x2, x);
      st.y2 = y;  // rows only grow
      ++st.area;
    }
  }
  s.order.resize(s.stats.size());
  for (size_t k = 0; k < s.order.size(); ++k) s.order[k] = static_cast<int>(k);
  std::sort(s.order.begin(), s.order.end(), [&](int a, int b) {
    const InstanceStats &sa = s.stats[static_cast<size_t>(a)], &sb = s.stats[static_cast<size_t>(b)];
    return sa.area != sb.area ? sa.area > sb.area : sa.handle < sb.handle;
  });
  const size_t keep = std::min(s.order.size(), static_cast<size_t>(max_detections));
  out->resize(keep);
  for (size_t k = 0; k < keep; ++k) {
    const InstanceStats& st = s.stats[static_cast<size_t>(s.order[k])];
    Detection& d = (*out)[k];
    d.box = {st.x1, st.y1, st.x2, st.y2};
    d.area = st.area;
    d.score = 1.0f;
    d.label_handle = st.handle;
    d.label_class.clear();
    d.mask = HandleRunsInBox(view.instances, st.handle, d.box);
    ComputeFeatures(view, st.handle, d.box, st.area, d.features.data());
  }
  return absl::OkStatus();
}

}  // namespace embert::sim::render
