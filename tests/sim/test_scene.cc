#include "test_scene.h"

#include <cstdio>
#include <cstdlib>

namespace embert::sim::testing {
namespace {

ObjectSpec Obj(ObjectClass c, const std::string& id, Vec3 center, const std::string& parent = "") {
  ObjectSpec o;
  o.cls = c;
  o.id = id;
  o.center = center;
  o.parent_id = parent;
  o.dirty = HasFlags(c, kCleanable);
  return o;
}

}  // namespace

SceneSpec KitchenScene() {
  SceneSpec s;
  s.name = "TestKitchen";
  for (int gx = 0; gx <= 6; ++gx) {
    for (int gz = 0; gz <= 3; ++gz) s.reachable.push_back({gx, gz});
  }
  s.agent = {{2, 2}, 0, 30};
  s.camera_height = 1.576;
  using C = ObjectClass;
  ObjectSpec counter = Obj(C::kCounterTop, "CounterTop", {0.5, 0.9, 1.2});
  counter.extents = {1.0, 0.06, 0.5};
  s.objects.push_back(counter);
  s.objects.push_back(Obj(C::kApple, "Apple", {0.5, 0.97, 1.1}, "CounterTop"));
  s.objects.push_back(Obj(C::kKnife, "Knife", {0.3, 0.94, 1.1}, "CounterTop"));
  s.objects.push_back(Obj(C::kPotato, "Potato", {0.6, 0.97, 1.05}, "CounterTop"));
  s.objects.push_back(Obj(C::kBowl, "Bowl", {0.2, 0.97, 1.25}, "CounterTop"));
  s.objects.push_back(Obj(C::kCup, "Cup", {0.7, 0.98, 1.25}, "CounterTop"));
  s.objects.push_back(Obj(C::kFork, "Fork", {0.4, 0.94, 1.3}, "CounterTop"));
  s.objects.push_back(Obj(C::kSpoon, "Spoon", {0.55, 0.94, 1.3}, "CounterTop"));
  s.objects.push_back(Obj(C::kPen, "Pen", {0.65, 0.94, 1.3}, "CounterTop"));
  s.objects.push_back(Obj(C::kMicrowave, "Microwave", {1.1, 1.08, 1.2}));
  s.objects.push_back(Obj(C::kCabinet, "Cabinet", {0.9, 0.4, 1.25}));
  s.objects.push_back(Obj(C::kMug, "Mug", {0.9, 0.3, 1.25}, "Cabinet"));
  s.objects.push_back(Obj(C::kCoffeeMachine, "CoffeeMachine", {0.0, 1.1, 1.2}));
  ObjectSpec fridge = Obj(C::kFridge, "Fridge", {0.5, 0.9, -0.35});
  fridge.extents = {0.6, 1.8, 0.3};
  s.objects.push_back(fridge);
  s.objects.push_back(Obj(C::kStatue, "Statue", {0.5, 1.0, -0.7}));
  s.objects.push_back(Obj(C::kSinkBasin, "SinkBasin", {-0.5, 0.85, 0.5}));
  s.objects.push_back(Obj(C::kFaucet, "Faucet", {-0.7, 1.0, 0.5}));
  s.objects.push_back(Obj(C::kSideTable, "SideTable", {1.8, 0.3, 0.5}));
  s.objects.push_back(Obj(C::kDeskLamp, "DeskLamp", {1.8, 0.85, 0.5}));
  return s;
}

ObjectHandle H(const World& w, const std::string& id) {
  const ObjectHandle h = w.FindById(id);
  if (h == kNoObject) {
    std::fprintf(stderr, "test scene has no object %s\n", id.c_str());
    std::abort();
  }
  return h;
}

uint64_t RunScript(World& w) {
  auto act = [&](ActionType t, const char* id = nullptr) {
    Action a;
    a.type = t;
    if (id) a.object = H(w, id);
    w.Act(a);
  };
  act(ActionType::kPickupObject, "Apple");
  act(ActionType::kOpenObject, "Microwave");
  act(ActionType::kPutObject, "Microwave");
  act(ActionType::kCloseObject, "Microwave");
  act(ActionType::kToggleObjectOn, "Microwave");
  act(ActionType::kToggleObjectOff, "Microwave");
  act(ActionType::kMoveAhead);
  act(ActionType::kMoveAhead);  // blocked
  act(ActionType::kLookDown);
  act(ActionType::kRotateRight);
  act(ActionType::kRotateLeft);
  act(ActionType::kPickupObject, "Knife");
  act(ActionType::kSliceObject, "Potato");
  return w.Hash();
}

}  // namespace embert::sim::testing
