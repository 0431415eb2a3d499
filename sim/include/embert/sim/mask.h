// Pixel masks over the front view, ALFRED's run-length encoding, and the
// interaction-target rule of DESIGN §4 (highest IoU between the action's mask
// and an object's instance pixels).
#ifndef EMBERT_SIM_MASK_H_
#define EMBERT_SIM_MASK_H_

#include <array>
#include <cstdint>
#include <vector>

#include "absl/functional/function_ref.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "embert/sim/object_handle.h"

namespace embert::sim {

// ALFRED's frame size.
inline constexpr int kFrameWidth = 300;
inline constexpr int kFrameHeight = 300;

// Per-pixel object handles of one view, row-major [height, width]; 0 = no object.
// The renderer fills it from its instance buffer.
struct InstanceMap {
  int width = kFrameWidth;
  int height = kFrameHeight;
  std::vector<ObjectHandle> handles;  // width * height entries

  // InvalidArgument unless the sizes are positive and handles has width*height entries.
  absl::Status Validate() const;
};

// A binary mask, row-major [height, width]; nonzero = inside.
struct PixelMask {
  int width = kFrameWidth;
  int height = kFrameHeight;
  std::vector<uint8_t> bits;  // width * height entries, 0 or 1

  absl::Status Validate() const;
  int64_t Count() const;  // pixels inside
};

// One run of ALFRED's mask encoding: pixels [start, start + length) of the
// row-major image are inside.
struct MaskRun {
  int64_t start = 0;
  int64_t length = 0;
};

// Decodes ALFRED's run-length pairs into a width x height mask. The runs must
// be sorted by start, non-overlapping, of positive length and inside the image;
// otherwise InvalidArgument naming the run index, its values and the limit.
// An empty list is a valid empty mask.
absl::StatusOr<PixelMask> DecodeMaskRuns(const std::vector<MaskRun>& runs, int width = kFrameWidth,
                                         int height = kFrameHeight);

// Decodes the flat form [start0, length0, start1, length1, ...] used in JSON
// and protobuf; an odd count is InvalidArgument.
absl::StatusOr<PixelMask> DecodeMaskPairs(const std::vector<int64_t>& flat, int width = kFrameWidth,
                                          int height = kFrameHeight);

// Encodes a mask as maximal runs, sorted (the inverse of DecodeMaskRuns).
std::vector<MaskRun> EncodeMaskRuns(const PixelMask& mask);

// The mask of the pixels whose handle is `handle`.
PixelMask MaskOfObject(const InstanceMap& instances, ObjectHandle handle);

// The chosen interaction target and its score.
struct MaskTarget {
  ObjectHandle handle = kNoObject;
  double iou = 0.0;  // |inst ∩ mask| / |inst ∪ mask|
};

// The eligible object whose instance pixels have the highest IoU with `mask`
// (ties go to the smaller handle). `eligible(h)` excludes objects: the world
// passes "not held, has an interaction property" (and visibility is checked by
// the caller). InvalidArgument if the sizes differ; NotFound if no eligible
// object overlaps the mask.
absl::StatusOr<MaskTarget> ResolveMaskTarget(const InstanceMap& instances, const PixelMask& mask,
                                             absl::FunctionRef<bool(ObjectHandle)> eligible);

}  // namespace embert::sim

#endif  // EMBERT_SIM_MASK_H_
