// Detections from a rendered view: every visible instance becomes a mask, a
// box, an area and a visual feature vector computed from the RGB pixels under
// its mask (DESIGN §5.4). The features never contain the class or the id;
// those ride along as labels for training targets and debugging only.
//
// Feature layout (kVisualFeatureDim = 256 floats, the model's
// visual_feature_dim for the small model):
//   [  0,  96) HSV colour histogram of the masked pixels, 24 hue x 4
//              saturation bins (hue-major), normalised to sum 1
//   [ 96, 224) HOG of the masked grey crop resized to 32x32: 2x2 blocks of
//              16x16, 2x2 cells of 8x8 per block, 8 orientation bins
//              (OpenCV's L2-Hys block normalisation)
//   [224, 231) Hu moments of the mask, -sign(h) log10|h| / 30, clipped to [-1, 1]
//   [231, 237) mean and standard deviation of R, G, B under the mask, / 255
//   [237, 253) 4x4 occupancy grid of the mask over its box (fraction inside)
//   [253, 256) box width / W, box height / H, area / box area
#ifndef EMBERT_SIM_RENDER_PERCEPTION_H_
#define EMBERT_SIM_RENDER_PERCEPTION_H_

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "embert/sim/mask.h"
#include "embert/sim/object_handle.h"
#include "embert/sim/render/renderer.h"

namespace embert::sim::render {

inline constexpr int kVisualFeatureDim = 256;
inline constexpr int kMaxFrontDetections = 36;
inline constexpr int kMaxSideDetections = 18;

// Offsets of the feature blocks (see the layout above).
inline constexpr int kFeatHsv = 0, kFeatHog = 96, kFeatHu = 224, kFeatColorStats = 231, kFeatOccupancy = 237,
                     kFeatBox = 253;

struct Detection {
  std::array<int, 4> box = {0, 0, 0, 0};  // x1, y1, x2, y2 in pixels, inclusive
  int64_t area = 0;                       // mask pixels
  float score = 1.0f;                     // rendered instances are certain
  std::vector<MaskRun> mask;              // ALFRED run-length pairs over the view
  std::array<float, kVisualFeatureDim> features{};

  // LABELS, not features: the true instance and class, for training targets
  // and debug output only. Never feed them to the model as inputs.
  ObjectHandle label_handle = kNoObject;
  std::string label_class;
};

// Stateless apart from scratch buffers; one per thread.
class Perception {
 public:
  Perception();
  ~Perception();
  Perception(const Perception&) = delete;
  Perception& operator=(const Perception&) = delete;

  // Fills *out with the `max_detections` largest visible instances of `view`
  // (largest area first, ties by smaller handle). label_class is left empty;
  // the panorama fills it from the scene. InvalidArgument if the view's
  // buffers do not match its size or max_detections < 0.
  absl::Status Detect(const RenderedView& view, int max_detections, std::vector<Detection>* out);

  // The feature vector of the pixels of `handle` inside `box` (exposed for tests).
  void ComputeFeatures(const RenderedView& view, ObjectHandle handle, const std::array<int, 4>& box,
                       int64_t area, float* features);

  struct Scratch;

 private:
  std::unique_ptr<Scratch> scratch_;
};

// The ALFRED runs of `handle` in `instances`, scanning only the rows and
// columns of `box` (which must contain every pixel of the handle). Equal to
// EncodeMaskRuns(MaskOfObject(instances, handle)), without a full-frame pass.
std::vector<MaskRun> HandleRunsInBox(const InstanceMap& instances, ObjectHandle handle,
                                     const std::array<int, 4>& box);

}  // namespace embert::sim::render

#endif  // EMBERT_SIM_RENDER_PERCEPTION_H_
