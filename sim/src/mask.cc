// ALFRED mask run-length coding and the IoU interaction rule.
#include "embert/sim/mask.h"

#include <algorithm>
#include <string>
#include <utility>

#include "absl/strings/str_cat.h"

namespace embert::sim {
namespace {

absl::Status CheckSize(const char* what, int width, int height, size_t n) {
  if (width <= 0 || height <= 0 || width > 1 << 14 || height > 1 << 14) {
    return absl::InvalidArgumentError(
        absl::StrCat(what, " size ", width, "x", height, " must be in 1..16384 on each side"));
  }
  if (n != static_cast<size_t>(width) * static_cast<size_t>(height)) {
    return absl::InvalidArgumentError(
        absl::StrCat(what, " has ", n, " entries, expected ", width, "*", height));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status InstanceMap::Validate() const {
  return CheckSize("instance map", width, height, handles.size());
}

absl::Status PixelMask::Validate() const { return CheckSize("mask", width, height, bits.size()); }

int64_t PixelMask::Count() const {
  int64_t n = 0;
  for (uint8_t b : bits) n += b != 0;
  return n;
}

absl::StatusOr<PixelMask> DecodeMaskRuns(const std::vector<MaskRun>& runs, int width, int height) {
  PixelMask mask;
  mask.width = width;
  mask.height = height;
  if (width <= 0 || height <= 0 || width > 1 << 14 || height > 1 << 14) {
    return absl::InvalidArgumentError(
        absl::StrCat("mask size ", width, "x", height, " must be in 1..16384 on each side"));
  }
  const int64_t total = static_cast<int64_t>(width) * height;
  // validate everything before writing, so a bad list allocates nothing big
  int64_t end_prev = 0;
  for (size_t i = 0; i < runs.size(); ++i) {
    const MaskRun& r = runs[i];
    if (r.start < 0 || r.length <= 0) {
      return absl::InvalidArgumentError(absl::StrCat("mask run ", i, " [", r.start, ", ", r.length,
                                                     "]: start must be >= 0 and length > 0"));
    }
    if (r.start < end_prev) {
      return absl::InvalidArgumentError(absl::StrCat("mask run ", i, " [", r.start, ", ", r.length,
                                                     "] starts before the end ", end_prev,
                                                     " of the previous run"));
    }
    if (r.start >= total || r.length > total - r.start) {
      return absl::InvalidArgumentError(absl::StrCat("mask run ", i, " [", r.start, ", ", r.length,
                                                     "] ends past the image (", total, " pixels)"));
    }
    end_prev = r.start + r.length;
  }
  mask.bits.assign(static_cast<size_t>(total), 0);
  for (const MaskRun& r : runs) {
    std::fill_n(mask.bits.begin() + r.start, r.length, uint8_t{1});
  }
  return mask;
}

absl::StatusOr<PixelMask> DecodeMaskPairs(const std::vector<int64_t>& flat, int width, int height) {
  if (flat.size() % 2 != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("mask has ", flat.size(), " numbers; it needs [start, length] pairs"));
  }
  std::vector<MaskRun> runs(flat.size() / 2);
  for (size_t i = 0; i < runs.size(); ++i) runs[i] = {flat[2 * i], flat[2 * i + 1]};
  return DecodeMaskRuns(runs, width, height);
}

std::vector<MaskRun> EncodeMaskRuns(const PixelMask& mask) {
  std::vector<MaskRun> runs;
  const int64_t n = static_cast<int64_t>(mask.bits.size());
  int64_t i = 0;
  while (i < n) {
    if (mask.bits[i] == 0) {
      ++i;
      continue;
    }
    int64_t j = i;
    while (j < n && mask.bits[j] != 0) ++j;
    runs.push_back({i, j - i});
    i = j;
  }
  return runs;
}

PixelMask MaskOfObject(const InstanceMap& instances, ObjectHandle handle) {
  PixelMask mask;
  mask.width = instances.width;
  mask.height = instances.height;
  mask.bits.resize(instances.handles.size());
  for (size_t i = 0; i < instances.handles.size(); ++i) {
    mask.bits[i] = instances.handles[i] == handle && handle != kNoObject;
  }
  return mask;
}

absl::StatusOr<MaskTarget> ResolveMaskTarget(const InstanceMap& instances, const PixelMask& mask,
                                             absl::FunctionRef<bool(ObjectHandle)> eligible) {
  if (absl::Status s = instances.Validate(); !s.ok()) return s;
  if (absl::Status s = mask.Validate(); !s.ok()) return s;
  if (instances.width != mask.width || instances.height != mask.height) {
    return absl::InvalidArgumentError(absl::StrCat("mask is ", mask.width, "x", mask.height,
                                                   " but the instance map is ", instances.width, "x",
                                                   instances.height));
  }
  // per handle: (pixels of the instance, pixels of the instance inside the mask)
  struct Count {
    ObjectHandle handle;
    int64_t inst;
    int64_t inter;
  };
  std::vector<Count> counts;
  int64_t mask_pixels = 0;
  ObjectHandle last = kNoObject;
  size_t last_index = 0;
  for (size_t i = 0; i < instances.handles.size(); ++i) {
    const bool in = mask.bits[i] != 0;
    mask_pixels += in;
    const ObjectHandle h = instances.handles[i];
    if (h == kNoObject) continue;
    if (h != last) {
      // instance maps are mostly long runs of one handle: cache the last slot
      auto it = std::find_if(counts.begin(), counts.end(), [h](const Count& c) { return c.handle == h; });
      if (it == counts.end()) {
        counts.push_back({h, 0, 0});
        it = counts.end() - 1;
      }
      last = h;
      last_index = static_cast<size_t>(it - counts.begin());
    }
    counts[last_index].inst += 1;
    counts[last_index].inter += in;
  }
  MaskTarget best;
  for (const Count& c : counts) {
    if (c.inter == 0 || !eligible(c.handle)) continue;
    const double iou = static_cast<double>(c.inter) / static_cast<double>(c.inst + mask_pixels - c.inter);
    if (iou > best.iou || (iou == best.iou && c.handle < best.handle)) best = {c.handle, iou};
  }
  if (best.handle == kNoObject) {
    return absl::NotFoundError(
        absl::StrCat("no interactable object under the mask (", mask_pixels, " pixels)"));
  }
  return best;
}

}  // namespace embert::sim
