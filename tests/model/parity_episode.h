// The model's inputs for one step of a recorded parity episode
// (train/embert/parity.py writes step.NNN.{features,boxes,counts,pose}: the
// features and boxes of every slot, view by view, the detections each view
// holds and the agent's yaw and horizon), shared by the parity and allocation
// tests so that both read an episode the same way.
#ifndef EMBERT_TESTS_MODEL_PARITY_EPISODE_H_
#define EMBERT_TESTS_MODEL_PARITY_EPISODE_H_

#include <cstdio>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

#include "embert/model/model.h"
#include "embert/model/safetensors.h"

namespace embert::model {

// step t's input; the storage keeps the feature vectors the detections point at
struct ParityStepInput {
  std::vector<float> features;
  std::vector<DetectionInput> dets[kNumViews];
  StepInput in;
};

// Fills *x with step t of `episode`: NOT_FOUND naming a tensor the file lacks,
// INVALID_ARGUMENT when the counts do not fit the boxes and features. Copying
// *x afterwards leaves its detections pointing at the original's features.
inline absl::Status ReadParityStep(const SafetensorsFile& episode, const ModelConfig& c, int t,
                                   ParityStepInput* x) {
  std::vector<float> boxes, counts, pose;
  for (auto [name, out] :
       {std::pair{"features", &x->features}, {"boxes", &boxes}, {"counts", &counts}, {"pose", &pose}}) {
    char key[64];
    std::snprintf(key, sizeof(key), "step.%03d.%s", t, name);
    absl::StatusOr<std::vector<float>> v = episode.ReadFloat(key);
    if (!v.ok()) return v.status();
    *out = *std::move(v);
  }
  const size_t slots = static_cast<size_t>(c.total_objects());
  if (counts.size() != kNumViews || pose.size() < 2 || boxes.size() < 4 * slots ||
      x->features.size() < slots * static_cast<size_t>(c.visual_feature_dim)) {
    return absl::InvalidArgumentError(absl::StrCat("parity step ", t, ": tensors do not fit the config"));
  }
  int slot = 0;
  for (int v = 0; v < kNumViews; ++v) {
    x->dets[v].clear();
    const int count = static_cast<int>(counts[v]);
    if (count < 0 || count > c.objects_per_view[v]) {
      return absl::InvalidArgumentError(absl::StrCat("parity step ", t, ": view ", v, " counts ", count));
    }
    for (int i = 0; i < count; ++i) {
      const size_t s = static_cast<size_t>(slot) + static_cast<size_t>(i);
      DetectionInput d;
      d.x1 = boxes[4 * s], d.y1 = boxes[4 * s + 1], d.x2 = boxes[4 * s + 2], d.y2 = boxes[4 * s + 3];
      d.score = 0.9f;  // the model reads no score
      d.features = x->features.data() + s * static_cast<size_t>(c.visual_feature_dim);
      x->dets[v].push_back(d);
    }
    x->in.views[v].detections = x->dets[v];
    slot += c.objects_per_view[v];
  }
  x->in.agent_yaw_deg = pose[0];
  x->in.camera_horizon_deg = pose[1];
  return absl::OkStatus();
}

}  // namespace embert::model

#endif  // EMBERT_TESTS_MODEL_PARITY_EPISODE_H_
