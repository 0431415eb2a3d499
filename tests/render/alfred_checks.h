// The rendering checks on ALFRED (issue 5), shared by the ctest subset and
// the embert-render-checks tool that produces the full figures:
//   agreement     rendered visibility vs the World's geometric visibility at
//                 every expert interaction (replayed by object id)
//   mask replay   the expert replayed through masks: each interaction's mask
//                 is the target's rendered mask in the front view
//   classifier    nearest-centroid on standardised visual features, fitted on
//                 train-scene renders, tested on valid_seen renders
#ifndef EMBERT_TESTS_RENDER_ALFRED_CHECKS_H_
#define EMBERT_TESTS_RENDER_ALFRED_CHECKS_H_

#include <map>
#include <string>
#include <vector>

#include "embert/sim/render/perception.h"
#include "embert/sim/render/renderer.h"
#include "embert/sim/replay.h"

namespace embert::render_checks {

struct AgreementCounts {
  int interactions = 0;
  int agree = 0;
  int rendered_only = 0;                   // pixels on screen, the World says not visible
  int geometric_only = 0;                  // the World says visible, no pixels (or out of range)
  std::vector<std::string> disagreements;  // "episode step Class: why"
  double rate() const { return interactions ? static_cast<double>(agree) / interactions : 0; }
};

struct MaskReplayCounts {
  int episodes = 0;
  int success = 0;
  int by_id_success = 0;              // the same experts replayed by object id (the baseline)
  int success_of_by_id = 0;           // through masks, among the by-id successes
  std::vector<std::string> failures;  // "episode step action: reason"
  double rate() const { return episodes ? static_cast<double>(success) / episodes : 0; }
  // what rendering loses: through masks vs by id, on the episodes the World replays by id
  double rate_of_by_id() const {
    return by_id_success ? static_cast<double>(success_of_by_id) / by_id_success : 0;
  }
};

// Replays `episode` twice: by id (agreement at each interaction) and through
// rendered masks (success at the end).
void CheckEpisode(const sim::ReplayEpisode& episode, sim::render::Renderer& renderer,
                  AgreementCounts* agreement, MaskReplayCounts* replay);

// Visual features with their class labels.
struct FeatureSet {
  std::vector<std::array<float, sim::render::kVisualFeatureDim>> features;
  std::vector<std::string> labels;
};

// Adds the detections (area >= min_area) of panoramas rendered along the
// expert path of `episode` (every `stride`-th step) to *out.
void CollectFeatures(const sim::ReplayEpisode& episode, sim::render::Renderer& renderer,
                     sim::render::Perception& perception, int stride, int min_area, FeatureSet* out);

struct ClassifierResult {
  int train = 0, test = 0, correct = 0, classes = 0;
  int test_unknown_class = 0;  // test samples of classes never seen in train (counted wrong)
  double accuracy() const { return test ? static_cast<double>(correct) / test : 0; }
};

// Nearest centroid in features standardised by the train mean and deviation.
ClassifierResult NearestCentroid(const FeatureSet& train, const FeatureSet& test);

}  // namespace embert::render_checks

#endif  // EMBERT_TESTS_RENDER_ALFRED_CHECKS_H_
