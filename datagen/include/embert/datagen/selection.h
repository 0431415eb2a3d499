// Which of a split's trajectories a shard run takes (docs/training.md,
// "Selection"), shared by `embert-sim datagen` and `embert dagger`:
//
//   std::vector<int> picked = SelectTrajectories(selection, source_size);
#ifndef EMBERT_DATAGEN_SELECTION_H_
#define EMBERT_DATAGEN_SELECTION_H_

#include <string>
#include <vector>

#include "absl/status/status.h"

namespace embert::datagen {

struct Selection {
  int stride = 1;  // >= 1
  int limit = 0;   // 0: all
  // train runs: leave out the development split's trajectories (sim::InDevSplit)
  bool leaves_out_dev = false;
};

// The indices in [0, count) taken: every stride-th from 0, without dev's when
// leaves_out_dev, then the first `limit` of those. Indices are train's sorted
// order when leaves_out_dev is set.
std::vector<int> SelectTrajectories(const Selection& selection, int count);

// Whether a run over the ALFRED split `split` leaves dev out: train, unless
// `include_dev` (--include-dev) asks for all of it.
bool LeavesOutDev(const std::string& split, bool include_dev);

// INVALID_ARGUMENT when --include-dev is given with a split other than train.
absl::Status CheckIncludeDev(const std::string& split, bool include_dev);

}  // namespace embert::datagen

#endif  // EMBERT_DATAGEN_SELECTION_H_
