// A small hand-built kitchen for action, goal and dynamics tests.
//
//   agent at cell (2, 2) = (0.5, 0.5), facing +z, horizon 30; cells gx 0..6, gz 0..3 free
//   +z (ahead):  CounterTop with Apple, Knife, Potato, Bowl, Cup, Fork, Spoon, Pen; Microwave; Cabinet
//                (closed) holding a Mug; CoffeeMachine
//   -z (behind): Fridge (closed), a Statue behind it
//   -x (left):   SinkBasin with its Faucet
//   +x (right):  DeskLamp on a SideTable
#ifndef EMBERT_TESTS_SIM_TEST_SCENE_H_
#define EMBERT_TESTS_SIM_TEST_SCENE_H_

#include <string>

#include "embert/sim/scene_spec.h"
#include "embert/sim/world.h"

namespace embert::sim::testing {

SceneSpec KitchenScene();

// Handle of the object with `id`, failing the test if it is missing.
ObjectHandle H(const World& w, const std::string& id);

// The scripted sequence used by the determinism tests; returns the final hash.
uint64_t RunScript(World& w);

}  // namespace embert::sim::testing

#endif  // EMBERT_TESTS_SIM_TEST_SCENE_H_
