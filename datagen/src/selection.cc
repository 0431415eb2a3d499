#include "embert/datagen/selection.h"

#include <algorithm>

#include "absl/strings/str_cat.h"

#include "embert/sim/alfred.h"

namespace embert::datagen {

std::vector<int> SelectTrajectories(const Selection& selection, int count) {
  std::vector<int> out;
  const int stride = std::max(1, selection.stride);
  for (int i = 0; i < count; i += stride) {
    if (selection.limit > 0 && static_cast<int>(out.size()) >= selection.limit) break;
    if (selection.leaves_out_dev && sim::InDevSplit(i)) continue;
    out.push_back(i);
  }
  return out;
}

bool LeavesOutDev(const std::string& split, bool include_dev) {
  return split == sim::kDevFolder && !include_dev;
}

absl::Status CheckIncludeDev(const std::string& split, bool include_dev) {
  if (!include_dev || split == sim::kDevFolder) return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrCat("--include-dev: only with --split ", sim::kDevFolder, ", not ", split));
}

}  // namespace embert::datagen
