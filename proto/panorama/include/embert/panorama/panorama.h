// The wire panorama (embert.v1.Panorama) on its way to the model: the one
// place that says what a wire box is and how a panorama becomes a model
// StepInput. Every path that feeds the model goes through here: embertd's
// Step, the client that cuts the simulator's observation to the model's
// limits, and embert-sim's DAgger rollouts.
//
// Box convention: a wire box is [x1, x2) x [y1, y2) in pixel edges, so x2 and
// y2 are one past the last pixel the detection covers (a one-pixel detection
// at column 7 is x1 = 7, x2 = 8). The model reads the same numbers
// (model::DetectionInput); the simulator's perception reports inclusive pixel
// indices and converts with WireBoxFromPixels.
#ifndef EMBERT_PANORAMA_PANORAMA_H_
#define EMBERT_PANORAMA_PANORAMA_H_

#include <array>
#include <vector>

#include "embert/model/model.h"
#include "embert/v1/common.pb.h"

namespace embert::panorama {

// The wire box of a detection covering pixel columns x1..x2 and rows y1..y2
// (inclusive indices, x1 <= x2, y1 <= y2).
void WireBoxFromPixels(int x1, int y1, int x2, int y2, v1::Box* out);
// The inverse: a wire box of whole pixel edges as inclusive pixel indices {x1, y1, x2, y2}.
std::array<int, 4> PixelsFromWireBox(const v1::Box& box);

// Cuts each view to at most objects_per_view[v] detections (the first ones:
// perception sorts by score) and drops what the model does not read (PNG
// frames, ground-truth labels), so that the panorama fits a model with these
// limits.
void FitPanorama(const std::array<int, model::kNumViews>& objects_per_view, v1::Panorama* panorama);

// A model StepInput built from a Panorama. The feature pointers point into the
// panorama, which must outlive this object and stay unmodified.
struct PanoramaInput {
  std::array<std::vector<model::DetectionInput>, model::kNumViews> detections;
  model::StepInput input;
};

// Fills `out` from a panorama with four views that fits the model (embertd
// checks that with ValidatePanorama first); no copy of the feature vectors.
// Reuses out's vectors, so a caller that keeps one PanoramaInput does not
// allocate per step.
void PanoramaToStepInput(const v1::Panorama& panorama, PanoramaInput* out);

}  // namespace embert::panorama

#endif  // EMBERT_PANORAMA_PANORAMA_H_
