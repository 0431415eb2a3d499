// Fuzz target for ALFRED's traj_data.json (sim/alfred.h): ParseTrajData, then
// BuildAlfredEpisode on the scene's real layout (data/alfred/layouts, read
// once per scene; a small open grid when the scene has none), then the
// expert's replay through the simulator core. Every step answers with a value
// or an error; none may crash.
#include <map>

#include "embert/sim/alfred.h"
#include "embert/sim/replay.h"
#include "fuzz_target.h"

namespace {

const embert::sim::AlfredLayout& LayoutOf(int scene_num) {
  static auto* layouts = new std::map<int, embert::sim::AlfredLayout>;
  auto it = layouts->find(scene_num);
  if (it != layouts->end()) return it->second;
  auto read = embert::sim::ReadAlfredLayout(embert::sim::DefaultAlfredRoot(), scene_num);
  embert::sim::AlfredLayout layout;
  if (read.ok()) {
    layout = *std::move(read);
  } else {
    for (int x = -4; x <= 4; ++x)
      for (int z = -4; z <= 4; ++z) layout.reachable.push_back({x, z});
    layout.receptacles.push_back({"Fridge|+01.00|+00.00|+00.50", 0.5, 0.5, 90, 30});
  }
  return layouts->emplace(scene_num, std::move(layout)).first->second;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto t = embert::sim::ParseTrajData(absl::string_view(reinterpret_cast<const char*>(data), size));
  if (!t.ok()) return 0;
  // scenes outside ALFRED's numbering share the fallback grid (and the cache stays small)
  const int scene = t->scene_num >= 1 && t->scene_num <= 430 ? t->scene_num : 0;
  auto episode = embert::sim::BuildAlfredEpisode(*t, LayoutOf(scene), "fuzz");
  if (!episode.ok()) return 0;
  embert::sim::ReplayExpert(*episode);
  return 0;
}
