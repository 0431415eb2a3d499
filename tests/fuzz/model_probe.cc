#include "model_probe.h"

#include <cmath>
#include <vector>

#include "fuzz_target.h"

namespace embert::fuzz {

absl::Status ProbeStep(const model::Model& model, model::Session& session) {
  const model::ModelConfig& c = model.config();
  std::vector<float> features(static_cast<size_t>(std::max(c.visual_feature_dim, 1)), 0.25f);
  model::DetectionInput d{10, 20, 60, 80, 0.9f, features.data()};
  model::StepInput input;
  for (int v = 0; v < model::kNumViews; ++v) {
    if (c.objects_per_view[static_cast<size_t>(v)] > 0)
      input.views[static_cast<size_t>(v)].detections = {&d, 1};
  }
  model::StepOutput out;
  absl::Status s = model.Step(session, input, &out);
  if (!s.ok()) return s;
  for (float p : out.action_probs) FUZZ_CHECK(std::isfinite(p), "a step gave action probability %g", p);
  for (float h : out.state) FUZZ_CHECK(std::isfinite(h), "a step gave state value %g", h);
  FUZZ_CHECK(out.action >= 0 && out.action < static_cast<int>(c.actions.size()), "action %d of %zu",
             out.action, c.actions.size());
  return s;
}

}  // namespace embert::fuzz
