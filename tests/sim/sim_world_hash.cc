// Prints the world hash after the scripted test-scene run (for the
// cross-process determinism test).
#include <cinttypes>
#include <cstdio>

#include "embert/sim/world.h"
#include "test_scene.h"

int main() {
  auto w = embert::sim::World::Create(embert::sim::testing::KitchenScene());
  if (!w.ok()) return 1;
  std::printf("%016" PRIx64 "\n", embert::sim::testing::RunScript(**w));
  return 0;
}
