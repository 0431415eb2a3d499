// embert-render-checks: the full figures of the rendering checks on ALFRED.
//   embert-render-checks [--root R] [--limit N] [--train-every K] [--verbose]
// prints agreement, replay-through-masks and classifier accuracy.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>

#include "alfred_checks.h"
#include "embert/sim/alfred.h"

namespace rc = embert::render_checks;
namespace sim = embert::sim;

int main(int argc, char** argv) {
  std::string root = sim::DefaultAlfredRoot();
  int limit = 0, train_every = 20, stride = 4, min_area = 100;
  bool verbose = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--root")
      root = next();
    else if (a == "--limit")
      limit = std::atoi(next().c_str());
    else if (a == "--train-every")
      train_every = std::max(1, std::atoi(next().c_str()));
    else if (a == "--stride")
      stride = std::max(1, std::atoi(next().c_str()));
    else if (a == "--min-area")
      min_area = std::atoi(next().c_str());
    else if (a == "--verbose")
      verbose = true;
    else {
      std::fprintf(stderr, "unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  auto renderer = sim::render::Renderer::Create({});
  if (!renderer.ok()) {
    std::fprintf(stderr, "%s\n", std::string(renderer.status().message()).c_str());
    return 1;
  }
  auto valid = sim::AlfredSource::Create(root, "valid_seen");
  auto train = sim::AlfredSource::Create(root, "train");
  if (!valid.ok() || !train.ok()) {
    std::fprintf(stderr, "ALFRED at %s: %s %s\n", root.c_str(), std::string(valid.status().message()).c_str(),
                 std::string(train.status().message()).c_str());
    return 1;
  }
  const auto t0 = std::chrono::steady_clock::now();
  rc::AgreementCounts agreement;
  rc::MaskReplayCounts replay;
  sim::render::Perception perception;
  rc::FeatureSet train_set, test_set;
  int load_errors = 0;
  const int n = limit > 0 ? std::min(limit, (*valid)->size()) : (*valid)->size();
  for (int i = 0; i < n; ++i) {
    auto ep = (*valid)->Load(i);
    if (!ep.ok()) {
      ++load_errors;
      replay.episodes++;
      replay.failures.push_back((*valid)->path(i) + ": " + std::string(ep.status().message()));
      continue;
    }
    rc::CheckEpisode(*ep, **renderer, &agreement, &replay);
    rc::CollectFeatures(*ep, **renderer, perception, stride, min_area, &test_set);
  }
  for (int i = 0; i < (*train)->size(); i += train_every) {
    auto ep = (*train)->Load(i);
    if (!ep.ok()) continue;
    rc::CollectFeatures(*ep, **renderer, perception, stride, min_area, &train_set);
  }
  const rc::ClassifierResult cls = rc::NearestCentroid(train_set, test_set);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (verbose) {
    for (const auto& d : agreement.disagreements) std::printf("disagree: %s\n", d.c_str());
    for (const auto& f : replay.failures) std::printf("mask replay: %s\n", f.c_str());
  }
  std::printf("valid_seen trajectories: %d (load errors %d)\n", n, load_errors);
  std::printf("agreement: %d/%d = %.2f%% (rendered only %d, geometric only %d)\n", agreement.agree,
              agreement.interactions, 100 * agreement.rate(), agreement.rendered_only,
              agreement.geometric_only);
  std::printf(
      "replay through masks: %d/%d = %.2f%%; by object id: %d/%d = %.2f%%; through masks among "
      "the by-id successes: %d/%d = %.2f%%\n",
      replay.success, replay.episodes, 100 * replay.rate(), replay.by_id_success, replay.episodes,
      100.0 * replay.by_id_success / std::max(1, replay.episodes), replay.success_of_by_id,
      replay.by_id_success, 100 * replay.rate_of_by_id());
  std::printf(
      "nearest centroid: train %d detections (every %d-th train trajectory, %d classes), test "
      "%d, top-1 %.2f%% (%d test samples of unseen classes), min area %d px, stride %d\n",
      cls.train, train_every, cls.classes, cls.test, 100 * cls.accuracy(), cls.test_unknown_class, min_area,
      stride);
  std::printf("wall %.1f s\n", secs);
  return 0;
}
