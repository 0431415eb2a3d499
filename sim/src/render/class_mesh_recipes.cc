// The class mesh recipes, one per ALFRED class, each in the unit cube
// [-0.5, 0.5]^3 with the front towards +z (data: class_mesh.cc reads it).
#include "class_mesh_recipe.h"

namespace embert::sim::render::mesh_recipe {

const std::map<std::string, Recipe>& Recipes() {
  static const auto* recipes = new std::map<std::string, Recipe>{
      // receptacles that open
      {"Fridge", [](Maker& m) { Openable(m, false, 0.05f, 0.1f); }},
      {"Microwave",
       [](Maker& m) {
         Openable(m, false, 0.08f, 0.0f);
         AddBox(m.accent(), {-0.5f, -0.5f, -0.5f}, {0.5f, -0.44f, 0.5f});
       }},
      {"Cabinet", [](Maker& m) { Openable(m, false, 0.06f, 0.3f); }},
      {"Drawer", [](Maker& m) { Openable(m, true, 0.06f, 0.2f); }},
      {"Safe",
       [](Maker& m) {
         Openable(m, false, 0.12f, 0.0f);
         AddCylinder(m.door_handle(), 2, {0, 0, 0.5f}, 0.06f, 0.15f, 0.15f, 10);
       }},
      {"Box",
       [](Maker& m) {
         AddHollowBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.44f, 0.5f}, 0.05f, true);
         AddBox(m.lid(), {-0.5f, 0.44f, -0.5f}, {0.5f, 0.5f, 0.5f});
       }},
      {"Laptop",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, -0.1f, 0.5f});
         AddBox(m.lid(), {-0.5f, -0.1f, -0.5f}, {0.5f, 0.3f, 0.5f});
       }},
      {"LaundryHamper",
       [](Maker& m) {
         AddCylinder(m.body(), 1, {0, -0.5f, 0}, 0.9f, 0.45f, 0.5f, 14);
         AddBox(m.lid(), {-0.5f, 0.4f, -0.5f}, {0.5f, 0.5f, 0.5f});
       }},
      // surfaces and furniture
      {"CounterTop",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.48f, 0.4f, 0.48f});
         AddBox(m.accent(), {-0.5f, 0.4f, -0.5f}, {0.5f, 0.5f, 0.5f});
       }},
      {"DiningTable", [](Maker& m) { Table(m, 0.08f, 0.08f, false); }},
      {"CoffeeTable", [](Maker& m) { Table(m, 0.2f, 0.15f, false); }},
      {"SideTable", [](Maker& m) { Table(m, 0.08f, 0.08f, true); }},
      {"Desk",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, 0.42f, -0.5f}, {0.5f, 0.5f, 0.5f});
         AddBox(m.accent(), {-0.5f, -0.5f, -0.5f}, {-0.4f, 0.42f, 0.5f});
         AddBox(m.accent(), {0.2f, -0.5f, -0.5f}, {0.5f, 0.42f, 0.5f});
       }},
      {"Chair",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.05f, -0.5f}, {0.5f, 0.05f, 0.5f});
         AddBox(m.body(), {-0.5f, 0.05f, -0.5f}, {0.5f, 0.5f, -0.38f});
         Table(m, 0.0f, 0.1f, false);
       }},
      {"ArmChair",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.0f, 0.5f});
         AddBox(m.body(), {-0.5f, 0.0f, -0.5f}, {0.5f, 0.5f, -0.25f});
         AddBox(m.accent(), {-0.5f, 0.0f, -0.25f}, {-0.32f, 0.2f, 0.5f});
         AddBox(m.accent(), {0.32f, 0.0f, -0.25f}, {0.5f, 0.2f, 0.5f});
       }},
      {"Sofa",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, -0.1f, 0.5f});
         AddBox(m.body(), {-0.5f, -0.1f, -0.5f}, {0.5f, 0.5f, -0.2f});
         AddBox(m.accent(), {-0.45f, -0.1f, -0.2f}, {0.45f, 0.05f, 0.45f});
       }},
      {"Bed",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, -0.1f, 0.5f});
         AddBox(m.accent(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, -0.42f});
         AddBox(m.accent(), {-0.4f, -0.1f, -0.4f}, {0.4f, 0.05f, -0.2f});
       }},
      {"Dresser",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.46f});
         for (float y : {-0.3f, 0.0f, 0.3f}) {
           AddBox(m.accent(), {-0.45f, y - 0.12f, 0.46f}, {0.45f, y + 0.12f, 0.5f});
         }
       }},
      {"Shelf",
       [](Maker& m) {
         for (float y : {-0.5f, -0.03f, 0.44f}) {
           AddBox(m.body(), {-0.5f, y, -0.5f}, {0.5f, y + 0.06f, 0.5f});
         }
         AddBox(m.accent(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, -0.44f});
       }},
      {"TVStand",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, 0.3f, -0.5f}, {0.5f, 0.5f, 0.5f});
         AddBox(m.accent(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.3f, -0.3f});
       }},
      {"Ottoman",
       [](Maker& m) {
         AddCylinder(m.body(), 1, {0, -0.3f, 0}, 0.8f, 0.5f, 0.5f, 16);
         AddCylinder(m.accent(), 1, {0, -0.5f, 0}, 0.2f, 0.35f, 0.35f, 10);
       }},
      {"Footstool",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, 0.2f, -0.5f}, {0.5f, 0.5f, 0.5f});
         Table(m, 0.0f, 0.15f, false);
       }},
      {"Cart",
       [](Maker& m) {
         for (float y : {-0.3f, 0.44f}) AddBox(m.body(), {-0.5f, y, -0.5f}, {0.5f, y + 0.06f, 0.5f});
         Table(m, 0.0f, 0.06f, false);
       }},
      {"Toilet",
       [](Maker& m) {
         AddCylinder(m.body(), 1, {0, -0.5f, 0.1f}, 0.5f, 0.3f, 0.4f, 14);
         AddBox(m.accent(), {-0.45f, -0.2f, -0.5f}, {0.45f, 0.5f, -0.2f});
         AddBox(m.lid(), {-0.4f, 0.0f, -0.2f}, {0.4f, 0.06f, 0.5f});
       }},
      {"LaundryHamperLid",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.2f, 0.5f});
         AddCylinder(m.accent(), 1, {0, 0.2f, 0}, 0.3f, 0.1f, 0.1f, 8);
       }},
      {"Lamp",
       [](Maker& m) {
         AddEllipsoid(m.accent(), {0, -0.3f, 0}, {0.35f, 0.2f, 0.35f}, 6, 10);
         AddCylinder(m.body(), 1, {0, -0.1f, 0}, 0.6f, 0.5f, 0.3f, 12);
       }},
      {"ShowerCurtain",
       [](Maker& m) {
         for (int k = 0; k < 5; ++k) {
           const float x = -0.5f + static_cast<float>(k) / 5.0f;
           AddBox(k % 2 ? m.accent() : m.body(), {x, -0.5f, -0.5f}, {x + 0.2f, 0.5f, 0.5f});
         }
       }},
      {"ShowerHead",
       [](Maker& m) {
         AddCylinder(m.accent(), 2, {0, 0.2f, -0.5f}, 0.5f, 0.1f, 0.1f, 8);
         AddCylinder(m.body(), 2, {0, 0.0f, 0.0f}, 0.5f, 0.2f, 0.5f, 12);
       }},
      {"Bathtub",
       [](Maker& m) {
         AddHollowBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.5f}, 0.08f, true);
         AddBox(m.accent(), {-0.5f, 0.42f, -0.5f}, {0.5f, 0.5f, -0.42f});
       }},
      {"BathtubBasin",
       [](Maker& m) {
         AddHollowBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.5f}, 0.04f, true);
         AddBox(m.accent(), {-0.46f, -0.5f, -0.46f}, {0.46f, -0.4f, 0.46f});
       }},
      {"Sink",
       [](Maker& m) {
         AddHollowBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.5f}, 0.05f, true);
         AddBox(m.accent(), {-0.5f, 0.44f, -0.5f}, {0.5f, 0.5f, -0.38f});
       }},
      {"SinkBasin",
       [](Maker& m) {
         AddHollowBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.5f}, 0.06f, true);
         AddCylinder(m.accent(), 1, {0, -0.5f, 0}, 0.12f, 0.12f, 0.12f, 8);
       }},
      {"StoveBurner",
       [](Maker& m) {
         AddCylinder(m.body(), 1, {0, -0.5f, 0}, 0.6f, 0.5f, 0.5f, 16);
         AddCylinder(m.accent(), 1, {0, 0.1f, 0}, 0.4f, 0.25f, 0.25f, 12);
       }},
      {"StoveKnob",
       [](Maker& m) {
         AddCylinder(m.body(), 2, {0, 0, -0.5f}, 0.6f, 0.5f, 0.5f, 12);
         AddBox(m.accent(), {-0.1f, -0.5f, 0.1f}, {0.1f, 0.5f, 0.5f});
       }},
      {"Faucet",
       [](Maker& m) {
         AddCylinder(m.body(), 1, {0, -0.5f, -0.3f}, 1.0f, 0.18f, 0.15f, 10);
         AddBox(m.accent(), {-0.1f, 0.3f, -0.3f}, {0.1f, 0.45f, 0.5f});
       }},
      {"CoffeeMachine",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, -0.1f});
         AddBox(m.body(), {-0.5f, 0.25f, -0.1f}, {0.5f, 0.5f, 0.5f});
         AddCylinder(m.accent(), 1, {0, -0.5f, 0.2f}, 0.5f, 0.25f, 0.2f, 12);
       }},
      {"Toaster",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.4f, 0.5f});
         AddBox(m.accent(), {-0.35f, 0.4f, -0.3f}, {-0.05f, 0.5f, 0.3f});
         AddBox(m.accent(), {0.05f, 0.4f, -0.3f}, {0.35f, 0.5f, 0.3f});
       }},
      {"GarbageCan",
       [](Maker& m) {
         // open at the top: what is thrown in shows from above, as in THOR
         AddOpenCylinder(m.body(), {0, -0.5f, 0}, 0.92f, 0.42f, 0.5f, 0.04f, 16);
         AddOpenCylinder(m.accent(), {0, 0.42f, 0}, 0.08f, 0.5f, 0.5f, 0.04f, 16, false);
       }},
      {"DeskLamp",
       [](Maker& m) {
         AddCylinder(m.accent(), 1, {0, -0.5f, 0}, 0.1f, 0.45f, 0.45f, 12);
         AddCylinder(m.accent(), 1, {0, -0.4f, 0}, 0.5f, 0.06f, 0.06f, 6);
         AddCylinder(m.body(), 1, {0, 0.1f, 0}, 0.4f, 0.5f, 0.25f, 14);
       }},
      {"FloorLamp",
       [](Maker& m) {
         AddCylinder(m.accent(), 1, {0, -0.5f, 0}, 0.05f, 0.4f, 0.4f, 12);
         AddCylinder(m.accent(), 1, {0, -0.45f, 0}, 0.75f, 0.05f, 0.05f, 6);
         AddCylinder(m.body(), 1, {0, 0.25f, 0}, 0.25f, 0.5f, 0.35f, 14);
       }},
      // flat things on walls
      {"Painting",
       [](Maker& m) {
         AddBox(m.accent(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.0f});
         AddBox(m.body(), {-0.4f, -0.4f, 0.0f}, {0.4f, 0.4f, 0.5f});
       }},
      {"Poster", [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.5f});
         AddBox(m.accent(), {-0.3f, 0.1f, 0.5f}, {0.3f, 0.35f, 0.52f});
       }},
      {"Mirror",
       [](Maker& m) {
         AddBox(m.accent(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.0f});
         AddEllipsoid(m.body(), {0, 0, 0.0f}, {0.45f, 0.45f, 0.5f}, 4, 16);
       }},
      {"Window",
       [](Maker& m) {
         AddBox(m.body(), {-0.45f, -0.45f, -0.2f}, {0.45f, 0.45f, 0.2f});
         AddBox(m.accent(), {-0.5f, -0.5f, -0.5f}, {0.5f, -0.45f, 0.5f});
         AddBox(m.accent(), {-0.5f, 0.45f, -0.5f}, {0.5f, 0.5f, 0.5f});
         AddBox(m.accent(), {-0.05f, -0.45f, -0.5f}, {0.05f, 0.45f, 0.5f});
       }},
      {"Blinds",
       [](Maker& m) {
         for (int k = 0; k < 6; ++k) {
           const float y = -0.5f + static_cast<float>(k) / 6.0f;
           AddBox(k % 2 ? m.accent() : m.body(), {-0.5f, y, -0.5f}, {0.5f, y + 1.0f / 6, 0.5f});
         }
       }},
      {"Curtains",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {-0.1f, 0.45f, 0.5f});
         AddBox(m.body(), {0.1f, -0.5f, -0.5f}, {0.5f, 0.45f, 0.5f});
         AddBox(m.accent(), {-0.5f, 0.45f, -0.5f}, {0.5f, 0.5f, 0.5f});
       }},
      {"ShowerDoor",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.5f});
         AddBox(m.accent(), {0.3f, -0.1f, 0.5f}, {0.4f, 0.1f, 0.55f});
       }},
      {"ShowerGlass",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.5f});
         AddBox(m.accent(), {-0.5f, 0.45f, -0.5f}, {0.5f, 0.5f, 0.5f});
       }},
      {"Television",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.2f});
         AddBox(m.accent(), {-0.45f, -0.4f, 0.2f}, {0.45f, 0.45f, 0.5f});
       }},
      {"LightSwitch",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.0f});
         AddBox(m.accent(), {-0.15f, -0.25f, 0.0f}, {0.15f, 0.25f, 0.5f});
       }},
      {"TowelHolder",
       [](Maker& m) {
         AddCylinder(m.body(), 0, {-0.5f, 0.3f, 0.3f}, 1.0f, 0.15f, 0.15f, 8);
         AddBox(m.accent(), {-0.5f, -0.5f, -0.5f}, {-0.4f, 0.5f, 0.5f});
         AddBox(m.accent(), {0.4f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.5f});
       }},
      {"HandTowelHolder",
       [](Maker& m) {
         AddCylinder(m.body(), 2, {0, 0.0f, -0.5f}, 1.0f, 0.5f, 0.5f, 8);
         AddBox(m.accent(), {-0.2f, -0.2f, -0.5f}, {0.2f, 0.2f, -0.3f});
       }},
      {"ToiletPaperHanger",
       [](Maker& m) {
         AddBox(m.accent(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, -0.3f});
         AddCylinder(m.body(), 0, {-0.5f, 0, 0.2f}, 1.0f, 0.2f, 0.2f, 8);
       }},
      {"Towel",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.5f});
         AddBox(m.accent(), {-0.5f, -0.35f, 0.5f}, {0.5f, -0.2f, 0.52f});
       }},
      {"HandTowel",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.5f});
         AddBox(m.accent(), {-0.1f, -0.5f, 0.5f}, {0.1f, 0.5f, 0.52f});
       }},
      {"Cloth",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.0f, 0.5f});
         AddBox(m.accent(), {-0.5f, 0.0f, -0.1f}, {0.5f, 0.5f, 0.1f});
       }},
      // round produce and balls
      {"Apple",
       [](Maker& m) {
         AddEllipsoid(m.body(), {0, -0.05f, 0}, {0.5f, 0.45f, 0.5f}, 8, 12);
         AddCylinder(m.accent(), 1, {0, 0.35f, 0}, 0.15f, 0.06f, 0.04f, 6);
       }},
      {"AppleSliced",
       [](Maker& m) {
         AddEllipsoid(m.body(), {0, 0, 0}, {0.5f, 0.5f, 0.2f}, 6, 12);
         AddBox(m.accent(), {-0.4f, -0.4f, 0.15f}, {0.4f, 0.4f, 0.22f});
       }},
      {"Tomato",
       [](Maker& m) {
         AddEllipsoid(m.body(), {0, 0, 0}, {0.5f, 0.4f, 0.5f}, 8, 12);
         AddCylinder(m.accent(), 1, {0, 0.35f, 0}, 0.15f, 0.25f, 0.05f, 6);
       }},
      {"TomatoSliced",
       [](Maker& m) {
         AddCylinder(m.body(), 1, {0, -0.5f, 0}, 1.0f, 0.5f, 0.5f, 12);
         AddCylinder(m.accent(), 1, {0, 0.4f, 0}, 0.12f, 0.3f, 0.3f, 10);
       }},
      {"Potato",
       [](Maker& m) {
         AddEllipsoid(m.body(), {0, 0, 0}, {0.5f, 0.5f, 0.5f}, 6, 9);
         AddEllipsoid(m.accent(), {0.3f, 0.2f, 0.3f}, {0.12f, 0.12f, 0.12f}, 3, 5);
       }},
      {"PotatoSliced",
       [](Maker& m) {
         AddCylinder(m.body(), 2, {0, 0, -0.5f}, 1.0f, 0.5f, 0.5f, 9);
         AddBox(m.accent(), {-0.3f, -0.3f, 0.45f}, {0.3f, 0.3f, 0.52f});
       }},
      {"Egg",
       [](Maker& m) {
         AddEllipsoid(m.body(), {0, -0.05f, 0}, {0.5f, 0.45f, 0.5f}, 8, 10);
         AddEllipsoid(m.accent(), {0, 0.25f, 0}, {0.3f, 0.25f, 0.3f}, 4, 8);
       }},
      {"EggCracked",
       [](Maker& m) {
         AddEllipsoid(m.body(), {0, 0, 0}, {0.5f, 0.2f, 0.5f}, 6, 12);
         AddEllipsoid(m.accent(), {0, 0.15f, 0}, {0.2f, 0.2f, 0.2f}, 4, 8);
       }},
      {"Lettuce",
       [](Maker& m) {
         AddEllipsoid(m.body(), {0, 0, 0}, {0.5f, 0.5f, 0.5f}, 8, 12);
         for (float x : {-0.25f, 0.25f}) {
           AddEllipsoid(m.accent(), {x, 0.2f, 0}, {0.25f, 0.3f, 0.4f}, 4, 8);
         }
       }},
      {"LettuceSliced",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.1f});
         AddBox(m.accent(), {-0.5f, -0.5f, 0.1f}, {0.5f, 0.5f, 0.5f});
       }},
      {"Bread",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.2f, 0.5f});
         AddCylinder(m.accent(), 0, {-0.5f, 0.2f, 0}, 1.0f, 0.45f, 0.45f, 12);
       }},
      {"BreadSliced",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.5f});
         AddBox(m.accent(), {-0.5f, 0.35f, -0.5f}, {0.5f, 0.5f, 0.52f});
       }},
      {"BasketBall",
       [](Maker& m) {
         AddEllipsoid(m.body(), {0, 0, 0}, {0.5f, 0.5f, 0.5f}, 8, 14);
         AddCylinder(m.accent(), 1, {0, -0.04f, 0}, 0.08f, 0.51f, 0.51f, 14);
       }},
      {"TeddyBear",
       [](Maker& m) {
         AddEllipsoid(m.body(), {0, -0.2f, 0}, {0.45f, 0.3f, 0.4f}, 6, 10);
         AddEllipsoid(m.body(), {0, 0.25f, 0}, {0.3f, 0.25f, 0.3f}, 6, 10);
         for (float x : {-0.25f, 0.25f}) {
           AddEllipsoid(m.accent(), {x, 0.45f, 0}, {0.1f, 0.05f, 0.1f}, 3, 6);
         }
       }},
      {"Pillow",
       [](Maker& m) {
         AddEllipsoid(m.body(), {0, 0, 0}, {0.5f, 0.5f, 0.5f}, 6, 12);
         AddBox(m.accent(), {-0.1f, -0.4f, 0.35f}, {0.1f, 0.4f, 0.45f});
       }},
      {"HousePlant",
       [](Maker& m) {
         AddCylinder(m.accent(), 1, {0, -0.5f, 0}, 0.4f, 0.3f, 0.4f, 12);
         AddEllipsoid(m.body(), {0, 0.2f, 0}, {0.5f, 0.3f, 0.5f}, 6, 10);
       }},
      // containers and kitchenware
      {"Mug",
       [](Maker& m) {
         AddCylinder(m.body(), 1, {-0.1f, -0.5f, 0}, 1.0f, 0.4f, 0.4f, 12);
         AddBox(m.accent(), {0.3f, -0.25f, -0.08f}, {0.5f, 0.25f, 0.08f});
       }},
      {"Cup",
       [](Maker& m) {
         AddCylinder(m.body(), 1, {0, -0.5f, 0}, 1.0f, 0.35f, 0.5f, 12);
         AddCylinder(m.accent(), 1, {0, 0.3f, 0}, 0.12f, 0.47f, 0.5f, 12);
       }},
      {"Bowl",
       [](Maker& m) {
         AddCylinder(m.body(), 1, {0, -0.5f, 0}, 1.0f, 0.3f, 0.5f, 16);
         AddCylinder(m.accent(), 1, {0, 0.5f, 0}, 0.01f, 0.45f, 0.45f, 16);
       }},
      {"Pot",
       [](Maker& m) {
         AddCylinder(m.body(), 1, {0, -0.5f, 0}, 0.9f, 0.4f, 0.4f, 14);
         AddBox(m.accent(), {-0.5f, 0.1f, -0.06f}, {0.5f, 0.2f, 0.06f});
       }},
      {"Pan",
       [](Maker& m) {
         AddCylinder(m.body(), 1, {-0.2f, -0.5f, 0}, 0.5f, 0.3f, 0.3f, 14);
         AddBox(m.accent(), {0.1f, -0.2f, -0.05f}, {0.5f, -0.05f, 0.05f});
       }},
      {"Kettle",
       [](Maker& m) {
         AddCylinder(m.body(), 1, {0, -0.5f, 0}, 0.75f, 0.45f, 0.3f, 12);
         AddBox(m.accent(), {-0.1f, 0.25f, -0.3f}, {0.1f, 0.5f, 0.3f});
         AddCylinder(m.accent(), 0, {0.3f, -0.2f, 0}, 0.2f, 0.08f, 0.04f, 6);
       }},
      {"Plate",
       [](Maker& m) {
         AddCylinder(m.body(), 1, {0, -0.5f, 0}, 0.6f, 0.35f, 0.5f, 18);
         AddCylinder(m.accent(), 1, {0, 0.1f, 0}, 0.05f, 0.3f, 0.3f, 14);
       }},
      {"Vase",
       [](Maker& m) {
         AddCylinder(m.body(), 1, {0, -0.5f, 0}, 0.6f, 0.3f, 0.5f, 12);
         AddCylinder(m.accent(), 1, {0, 0.1f, 0}, 0.4f, 0.2f, 0.3f, 10);
       }},
      {"WateringCan",
       [](Maker& m) {
         AddCylinder(m.body(), 1, {-0.15f, -0.5f, 0}, 0.8f, 0.35f, 0.35f, 12);
         AddCylinder(m.accent(), 0, {0.15f, -0.2f, 0}, 0.35f, 0.1f, 0.05f, 6);
       }},
      {"Candle",
       [](Maker& m) {
         AddCylinder(m.body(), 1, {0, -0.5f, 0}, 0.85f, 0.5f, 0.5f, 12);
         AddCylinder(m.accent(), 1, {0, 0.35f, 0}, 0.15f, 0.1f, 0.05f, 6);
       }},
      {"ToiletPaper",
       [](Maker& m) {
         AddCylinder(m.body(), 1, {0, -0.5f, 0}, 1.0f, 0.5f, 0.5f, 12);
         AddCylinder(m.accent(), 1, {0, -0.5f, 0}, 1.02f, 0.2f, 0.2f, 8);
       }},
      {"ToiletPaperRoll",
       [](Maker& m) {
         AddCylinder(m.accent(), 1, {0, -0.5f, 0}, 1.0f, 0.5f, 0.5f, 10);
         AddCylinder(m.body(), 1, {0, 0.4f, 0}, 0.12f, 0.3f, 0.3f, 8);
       }},
      {"PaperTowelRoll",
       [](Maker& m) {
         AddCylinder(m.body(), 1, {0, -0.5f, 0}, 1.0f, 0.5f, 0.5f, 12);
         AddCylinder(m.accent(), 1, {0, -0.1f, 0}, 0.2f, 0.52f, 0.52f, 12);
       }},
      {"PaperTowel",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.5f});
         AddBox(m.accent(), {-0.5f, -0.5f, 0.5f}, {0.5f, -0.3f, 0.52f});
       }},
      {"Glassbottle", [](Maker& m) { Bottle(m, 0.55f, 0.5f, 0.18f, false); }},
      {"WineBottle", [](Maker& m) { Bottle(m, 0.65f, 0.45f, 0.12f, false); }},
      {"SoapBottle", [](Maker& m) { Bottle(m, 0.7f, 0.5f, 0.15f, true); }},
      {"SprayBottle",
       [](Maker& m) {
         Bottle(m, 0.6f, 0.4f, 0.15f, false);
         AddBox(m.accent(), {0.0f, 0.3f, -0.1f}, {0.5f, 0.45f, 0.1f});
       }},
      {"PepperShaker", [](Maker& m) { Bottle(m, 0.8f, 0.5f, 0.3f, false); }},
      {"SaltShaker", [](Maker& m) { Bottle(m, 0.8f, 0.45f, 0.45f, true); }},
      // utensils and long things, along local x
      {"Knife", [](Maker& m) { Utensil(m, 0.35f, 0.12f, 0); }},
      {"ButterKnife", [](Maker& m) { Utensil(m, 0.5f, 0.2f, 0); }},
      {"Fork", [](Maker& m) { Utensil(m, 0.55f, 0.4f, 2); }},
      {"Spoon", [](Maker& m) { Utensil(m, 0.6f, 0.45f, 1); }},
      {"Ladle", [](Maker& m) { Utensil(m, 0.55f, 0.5f, 1); }},
      {"Spatula",
       [](Maker& m) {
         Utensil(m, 0.55f, 0.45f, 0);
         AddBox(m.accent(), {0.3f, 0.2f, -0.1f}, {0.45f, 0.25f, 0.1f});
       }},
      {"Pen", [](Maker& m) { Utensil(m, 0.3f, 0.45f, 3); }},
      {"Pencil", [](Maker& m) { Utensil(m, 0.8f, 0.4f, 3); }},
      {"BaseballBat", [](Maker& m) { Utensil(m, 0.4f, 0.35f, 3); }},
      {"Plunger",
       [](Maker& m) {
         AddCylinder(m.accent(), 1, {0, -0.1f, 0}, 0.6f, 0.08f, 0.08f, 6);
         AddCylinder(m.body(), 1, {0, -0.5f, 0}, 0.4f, 0.5f, 0.2f, 12);
       }},
      {"ScrubBrush",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.0f, 0.5f});
         AddBox(m.accent(), {-0.4f, 0.0f, -0.1f}, {0.4f, 0.5f, 0.1f});
       }},
      {"TennisRacket",
       [](Maker& m) {
         AddBox(m.accent(), {-0.5f, -0.1f, -0.5f}, {-0.1f, 0.1f, 0.5f});
         AddEllipsoid(m.body(), {0.2f, 0, 0}, {0.3f, 0.5f, 0.5f}, 4, 12);
       }},
      // small flat things
      {"Book",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.45f}, {0.5f, 0.5f, 0.5f});
         AddBox(m.accent(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, -0.45f});
       }},
      {"CellPhone",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.2f, 0.5f});
         AddBox(m.accent(), {-0.42f, 0.2f, -0.4f}, {0.42f, 0.5f, 0.4f});
       }},
      {"CreditCard",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.5f});
         AddBox(m.accent(), {-0.5f, 0.5f, 0.1f}, {0.5f, 0.55f, 0.3f});
       }},
      {"KeyChain",
       [](Maker& m) {
         AddCylinder(m.accent(), 1, {-0.25f, -0.5f, 0}, 1.0f, 0.25f, 0.25f, 10);
         AddBox(m.body(), {0.0f, -0.5f, -0.12f}, {0.5f, 0.5f, 0.12f});
       }},
      {"CD",
       [](Maker& m) {
         AddCylinder(m.body(), 1, {0, -0.5f, 0}, 1.0f, 0.5f, 0.5f, 18);
         AddCylinder(m.accent(), 1, {0, -0.5f, 0}, 1.05f, 0.15f, 0.15f, 8);
       }},
      {"RemoteControl",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.3f, 0.5f});
         for (float x : {-0.3f, 0.0f, 0.3f}) {
           AddBox(m.accent(), {x - 0.08f, 0.3f, -0.25f}, {x + 0.08f, 0.5f, 0.25f});
         }
       }},
      {"Newspaper",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.2f, 0.5f});
         AddBox(m.accent(), {-0.45f, 0.2f, -0.45f}, {0.0f, 0.5f, 0.45f});
       }},
      {"Watch",
       [](Maker& m) {
         AddBox(m.accent(), {-0.5f, -0.5f, -0.15f}, {0.5f, -0.1f, 0.15f});
         AddCylinder(m.body(), 1, {0, -0.1f, 0}, 0.6f, 0.3f, 0.3f, 12);
       }},
      {"SoapBar",
       [](Maker& m) {
         AddEllipsoid(m.body(), {0, -0.1f, 0}, {0.5f, 0.4f, 0.5f}, 4, 10);
         AddBox(m.accent(), {-0.2f, 0.2f, -0.2f}, {0.2f, 0.5f, 0.2f});
       }},
      {"DishSponge",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.1f, 0.5f});
         AddBox(m.accent(), {-0.5f, 0.1f, -0.5f}, {0.5f, 0.5f, 0.5f});
       }},
      {"TissueBox",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.3f, 0.5f});
         AddEllipsoid(m.accent(), {0, 0.3f, 0}, {0.25f, 0.2f, 0.15f}, 4, 8);
       }},
      {"AlarmClock",
       [](Maker& m) {
         AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.3f});
         AddCylinder(m.accent(), 2, {0, 0, 0.3f}, 0.2f, 0.4f, 0.4f, 12);
       }},
      {"Statue",
       [](Maker& m) {
         AddBox(m.accent(), {-0.5f, -0.5f, -0.5f}, {0.5f, -0.3f, 0.5f});
         AddCylinder(m.body(), 1, {0, -0.3f, 0}, 0.55f, 0.35f, 0.15f, 8);
         AddEllipsoid(m.body(), {0, 0.35f, 0}, {0.2f, 0.15f, 0.2f}, 4, 8);
       }},
      {"Boots",
       [](Maker& m) {
         for (float x : {-0.5f, 0.05f}) {
           AddBox(m.body(), {x, -0.5f, -0.5f}, {x + 0.45f, 0.5f, -0.1f});
           AddBox(m.accent(), {x, -0.5f, -0.1f}, {x + 0.45f, -0.2f, 0.5f});
         }
       }},
  };
  return *recipes;
}

}  // namespace embert::sim::render::mesh_recipe
