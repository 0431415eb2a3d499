// Random but valid panoramas for load generation and tests.
#ifndef EMBERT_CLIENT_RANDOM_PANORAMA_H_
#define EMBERT_CLIENT_RANDOM_PANORAMA_H_

#include <array>
#include <cstdint>
#include <random>

#include "embert/v1/agent.pb.h"

namespace embert::client {

// What a panorama must fit, as GetModelInfo reports it.
struct PanoramaShape {
  int feature_dim = 2048;
  std::array<int, 4> max_per_view = {36, 18, 18, 18};
  int width = 300;
  int height = 300;
};

PanoramaShape ShapeFromModelInfo(const v1::ModelInfo& info);

// Detections per view uniform in [min(1, max), max] (all `max` when `full`),
// boxes inside the frame with x1 <= x2 and y1 <= y2, scores in [0, 1],
// features uniform in [0, 1), a one-run mask per detection, yaw in
// {0, 90, 180, 270}, horizon in {-30, ..., 60} by 15. Deterministic for a seed.
v1::Panorama RandomPanorama(const PanoramaShape& shape, std::mt19937_64& rng, bool full = false);

}  // namespace embert::client

#endif  // EMBERT_CLIENT_RANDOM_PANORAMA_H_
