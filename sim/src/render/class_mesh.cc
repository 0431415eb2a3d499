#include "embert/sim/render/class_mesh.h"

#include <cmath>
#include <cstdint>
#include <string>

#include "absl/strings/match.h"
#include "class_mesh_recipe.h"

namespace embert::sim::render {

namespace mesh_recipe {

// hollow cabinet-like body with a hinged door or a sliding drawer on the front
void Openable(Maker& m, bool drawer, float wall, float handle_y) {
  AddHollowBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.44f}, wall, false);
  if (drawer) {
    AddBox(m.drawer(), {-0.48f, -0.48f, 0.44f}, {0.48f, 0.48f, 0.5f});
    AddHollowBox(m.drawer(), {-0.44f, -0.46f, -0.4f}, {0.44f, 0.1f, 0.44f}, 0.04f, true);
    AddBox(m.drawer_handle(), {-0.2f, handle_y - 0.05f, 0.5f}, {0.2f, handle_y + 0.05f, 0.56f});
  } else {
    AddBox(m.door(), {-0.5f, -0.5f, 0.44f}, {0.5f, 0.5f, 0.5f});
    AddBox(m.door_handle(), {0.3f, handle_y - 0.15f, 0.5f}, {0.4f, handle_y + 0.15f, 0.56f});
  }
}

void Table(Maker& m, float top, float leg, bool round) {
  if (round) {
    AddCylinder(m.body(), 1, {0, 0.5f - top, 0}, top, 0.5f, 0.5f, 20);
    AddCylinder(m.accent(), 1, {0, -0.5f, 0}, 1.0f - top, 0.08f, 0.08f, 8);
    return;
  }
  AddBox(m.body(), {-0.5f, 0.5f - top, -0.5f}, {0.5f, 0.5f, 0.5f});
  for (float x : {-0.5f, 0.5f - leg}) {
    for (float z : {-0.5f, 0.5f - leg}) {
      AddBox(m.accent(), {x, -0.5f, z}, {x + leg, 0.5f - top, z + leg});
    }
  }
}

void Bottle(Maker& m, float body_h, float r, float neck_r, bool square) {
  if (square) {
    AddBox(m.body(), {-r, -0.5f, -r}, {r, -0.5f + body_h, r});
  } else {
    AddCylinder(m.body(), 1, {0, -0.5f, 0}, body_h, r, r, 12);
  }
  AddCylinder(m.accent(), 1, {0, -0.5f + body_h, 0}, 1.0f - body_h, neck_r, neck_r * 0.8f, 8);
}

void Utensil(Maker& m, float handle_frac, float head_w, int head_kind) {
  // lies along x: handle at -x, head at +x
  const float split = -0.5f + handle_frac;
  AddBox(m.accent(), {-0.5f, -0.5f, -0.12f}, {split, 0.5f, 0.12f});
  if (head_kind == 0) {  // flat blade
    AddBox(m.body(), {split, -0.5f, -head_w}, {0.5f, 0.2f, head_w});
  } else if (head_kind == 1) {  // bowl (spoon, ladle)
    AddEllipsoid(m.body(), {(split + 0.5f) * 0.5f, 0, 0}, {(0.5f - split) * 0.5f, 0.5f, head_w}, 4, 10);
  } else if (head_kind == 2) {  // tines
    for (int k = 0; k < 4; ++k) {
      const float z = -head_w + (2 * head_w) * static_cast<float>(k) / 3.0f;
      AddBox(m.body(), {split, -0.5f, z - 0.05f}, {0.5f, 0.5f, z + 0.05f});
    }
  } else {  // thick club or brush head
    AddCylinder(m.body(), 0, {split, 0, 0}, 0.5f - split, head_w, head_w * 1.2f, 10);
  }
}

}  // namespace mesh_recipe

namespace {

using mesh_recipe::ClassColors;
using mesh_recipe::Maker;

Vec3 HsvToRgb(float h, float s, float v) {
  const float c = v * s;
  const float hp = std::fmod(h, 1.0f) * 6.0f;
  const float x = c * (1.0f - std::fabs(std::fmod(hp, 2.0f) - 1.0f));
  Vec3 rgb = {0, 0, 0};
  if (hp < 1)
    rgb = {c, x, 0};
  else if (hp < 2)
    rgb = {x, c, 0};
  else if (hp < 3)
    rgb = {0, c, x};
  else if (hp < 4)
    rgb = {0, x, c};
  else if (hp < 5)
    rgb = {x, 0, c};
  else
    rgb = {c, 0, x};
  const float m = v - c;
  return {rgb[0] + m, rgb[1] + m, rgb[2] + m};
}

// colours sit at the centres of the perception histogram's 24 hue x 4
// saturation bins; neighbouring indices differ by 5 hue bins, and indices that
// share a primary (i, i + 72) get accents 5 bins apart
ClassColors ColorsFor(int index) {
  const int i = index < 0 ? 0 : index;
  const int hue_bin = (i * 5) % 24;
  const float sat_levels[3] = {0.875f, 0.625f, 0.375f};
  const float primary_sat = sat_levels[(i / 24) % 3];
  const int accent_bin = (hue_bin + 12 + 5 * (i / 72)) % 24;
  const float h = (static_cast<float>(hue_bin) + 0.5f) / 24.0f;
  const float ha = (static_cast<float>(accent_bin) + 0.5f) / 24.0f;
  return {HsvToRgb(h, primary_sat, 0.9f), HsvToRgb(ha, 0.875f, 0.8f)};
}

// a shape for names outside the table, from a hash of the name
void GenericShape(Maker& m, absl::string_view name) {
  uint32_t h = 2166136261u;
  for (char c : name) h = (h ^ static_cast<uint8_t>(c)) * 16777619u;
  switch (h % 3) {
    case 0:
      AddBox(m.body(), {-0.5f, -0.5f, -0.5f}, {0.5f, 0.3f, 0.5f});
      AddBox(m.accent(), {-0.3f, 0.3f, -0.3f}, {0.3f, 0.5f, 0.3f});
      break;
    case 1:
      AddCylinder(m.body(), 1, {0, -0.5f, 0}, 0.8f, 0.5f, 0.4f, 12);
      AddEllipsoid(m.accent(), {0, 0.35f, 0}, {0.3f, 0.15f, 0.3f}, 4, 8);
      break;
    default:
      AddEllipsoid(m.body(), {0, 0, 0}, {0.5f, 0.5f, 0.5f}, 6, 10);
      AddBox(m.accent(), {-0.1f, 0.3f, -0.1f}, {0.1f, 0.5f, 0.1f});
      break;
  }
}

}  // namespace

ClassMesh BuildClassMesh(absl::string_view class_name, int class_index) {
  Maker m(class_name, ColorsFor(class_index));
  const auto& recipes = mesh_recipe::Recipes();
  auto it = recipes.find(std::string(class_name));
  if (it != recipes.end()) {
    it->second(m);
  } else {
    GenericShape(m, class_name);
  }
  return m.Take();
}

ClassMesh BuildShellMesh(absl::string_view piece) {
  ClassMesh mesh;
  mesh.class_name = std::string(piece);
  MeshPart part;
  part.name = "body";
  if (piece == "Floor")
    part.color = {0.5f, 0.38f, 0.27f};
  else if (piece == "Ceiling")
    part.color = {0.92f, 0.92f, 0.92f};
  else
    part.color = {0.86f, 0.85f, 0.8f};
  AddBox(&part, {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.5f});
  mesh.parts.push_back(std::move(part));
  return mesh;
}

PartMotion MotionFromNodeName(absl::string_view node_name) {
  if (absl::StartsWith(node_name, "door")) return PartMotion::kHingeLeft;
  if (absl::StartsWith(node_name, "drawer")) return PartMotion::kSlideFront;
  if (absl::StartsWith(node_name, "lid")) return PartMotion::kHingeBack;
  return PartMotion::kFixed;
}

}  // namespace embert::sim::render
