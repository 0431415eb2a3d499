// Fuzz target for the procedural tasks' traj_data.json
// (sim/procgen/traj_json.h): what FromTrajJson accepts builds a world and
// its expert replays through the simulator core; an accepted task writes
// JSON that reads back to the same JSON.
#include "embert/sim/procgen/traj_json.h"
#include "embert/sim/replay.h"
#include "fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto t = embert::sim::procgen::FromTrajJson(absl::string_view(reinterpret_cast<const char*>(data), size));
  if (!t.ok()) return 0;
  const std::string json = embert::sim::procgen::ToTrajJson(*t);
  auto again = embert::sim::procgen::FromTrajJson(json);
  FUZZ_CHECK(again.ok(), "an accepted task's JSON is refused: %s", again.status().ToString().c_str());
  FUZZ_CHECK(embert::sim::procgen::ToTrajJson(*again) == json, "the task's JSON does not round-trip");
  embert::sim::ReplayExpert(embert::sim::procgen::ToReplayEpisode(*t));
  return 0;
}
