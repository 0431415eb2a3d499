// Fuzz target for DecodeMaskPairs: a seed corpus of valid and invalid run
// lists plus deterministic mutations; must never crash, and every accepted
// mask must re-encode to the same canonical runs.
#include <cstdint>
#include <cstdio>
#include <random>
#include <vector>

#include "embert/sim/mask.h"

namespace {

int CheckOne(const std::vector<int64_t>& flat) {
  auto mask = embert::sim::DecodeMaskPairs(flat);
  if (!mask.ok()) return 0;
  const auto runs = embert::sim::EncodeMaskRuns(*mask);
  auto again = embert::sim::DecodeMaskRuns(runs);
  if (!again.ok() || again->bits != mask->bits) {
    std::fprintf(stderr, "round trip failed for a list of %zu numbers\n", flat.size());
    return 1;
  }
  return 0;
}

}  // namespace

int main() {
  std::vector<std::vector<int64_t>> seeds = {
      {},        {0, 1},         {0, 90000},     {100, 20, 400, 20, 89990, 10},
      {5, 0},    {10, 5, 12, 1}, {89999, 2},     {-1, 3},
      {1, 2, 3}, {0, INT64_MAX}, {INT64_MAX, 1}, {300, 300, 900, 300, 1500, 300}};
  std::mt19937_64 rng(1234);
  int failures = 0;
  for (const auto& s : seeds) failures += CheckOne(s);
  const int64_t specials[] = {0, 1, -1, 299, 300, 89999, 90000, INT64_MAX, INT64_MIN, 1 << 30};
  for (int iter = 0; iter < 5000; ++iter) {
    std::vector<int64_t> v = seeds[rng() % seeds.size()];
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      switch (rng() % 5) {
        case 0:  // replace a number with a special value
          if (!v.empty()) v[rng() % v.size()] = specials[rng() % 10];
          break;
        case 1:  // truncate
          if (!v.empty()) v.resize(rng() % v.size());
          break;
        case 2:  // append a random pair
          v.push_back(static_cast<int64_t>(rng() % 100000));
          v.push_back(static_cast<int64_t>(rng() % 500));
          break;
        case 3:  // splice with another seed
          for (int64_t x : seeds[rng() % seeds.size()]) v.push_back(x);
          break;
        default:  // flip bits of a number
          if (!v.empty()) v[rng() % v.size()] ^= int64_t{1} << (rng() % 63);
          break;
      }
    }
    failures += CheckOne(v);
  }
  std::printf("mask_rle_fuzz: %d failures\n", failures);
  return failures == 0 ? 0 : 1;
}
