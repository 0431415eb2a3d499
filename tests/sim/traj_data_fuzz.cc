// Fuzz target for ParseTrajData and BuildAlfredEpisode: seeds (a real
// valid_seen traj_data.json and a minimal one) plus deterministic mutations
// (byte flips, truncations, splices, huge numbers). Must never crash; every
// parse either succeeds or returns an error.
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "embert/sim/alfred.h"
#include "embert/sim/replay.h"

namespace {

const char* kMinimal = R"({"task_type": "pick_and_place_simple",
 "pddl_params": {"object_target": "Apple", "parent_target": "Fridge", "object_sliced": false},
 "scene": {"scene_num": 1, "init_action": {"x": 0.0, "y": 0.9, "z": 0.0, "rotation": 90, "horizon": 30},
           "object_poses": [{"objectName": "Apple_1", "position": {"x": 0.5, "y": 0.9, "z": 0.0}}]},
 "plan": {"low_actions": [{"api_action": {"action": "MoveAhead"}, "high_idx": 0},
   {"api_action": {"action": "PickupObject", "objectId": "Apple|+00.50|+00.90|00.00"}, "high_idx": 1}]}})";

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> seeds = {kMinimal, "{}", "[]", "", "{\"task_type\": 5}"};
  if (argc > 1) {
    auto real = embert::sim::ReadTextFile(argv[1]);
    if (real.ok()) seeds.push_back(*real);
  }
  embert::sim::AlfredLayout layout;
  for (int x = -4; x <= 4; ++x)
    for (int z = -4; z <= 4; ++z) layout.reachable.push_back({x, z});
  layout.receptacles.push_back({"Fridge|+01.00|+00.00|+00.50", 0.5, 0.5, 90, 30});
  std::mt19937_64 rng(4321);
  const char* tokens[] = {
      "1e308",           "-1e308", "null",   "[]", "{}", "\"\"", "NaN", "99999999999999999999",
      "\"Apple|x|y|z\"", "true",   "\"|||\""};
  int parsed = 0, built = 0;
  const int iterations = 3000;
  for (int iter = 0; iter < iterations + static_cast<int>(seeds.size()); ++iter) {
    std::string s = seeds[static_cast<size_t>(iter) % seeds.size()];
    if (iter >= static_cast<int>(seeds.size()) && !s.empty()) {
      const int edits = 1 + static_cast<int>(rng() % 4);
      for (int e = 0; e < edits && !s.empty(); ++e) {
        const size_t pos = rng() % s.size();
        switch (rng() % 4) {
          case 0:
            s[pos] = static_cast<char>(rng() % 256);
            break;
          case 1:
            s.resize(pos);
            break;
          case 2:
            s.insert(pos, tokens[rng() % 11]);
            break;
          default: {
            const std::string& other = seeds[rng() % seeds.size()];
            if (!other.empty()) s.insert(pos, other.substr(rng() % other.size(), 64));
          }
        }
        if (s.empty()) break;
      }
    }
    auto t = embert::sim::ParseTrajData(s);
    if (!t.ok()) continue;
    ++parsed;
    auto ep = embert::sim::BuildAlfredEpisode(*t, layout, "fuzz");
    if (!ep.ok()) continue;
    ++built;
    // whatever was built must replay without crashing (failures are fine)
    embert::sim::ReplayExpert(*ep);
  }
  std::printf("traj_data_fuzz: %d inputs, %d parsed, %d built\n", iterations, parsed, built);
  return parsed > 0 ? 0 : 1;
}
