// The class mesh recipes (internal to the asset generator): the table of
// recipes, one per class, in class_mesh_recipes.cc, and the maker and shape
// helpers the recipes are written with, defined in class_mesh.cc.
#ifndef EMBERT_SIM_SRC_RENDER_CLASS_MESH_RECIPE_H_
#define EMBERT_SIM_SRC_RENDER_CLASS_MESH_RECIPE_H_

#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/string_view.h"
#include "embert/sim/render/class_mesh.h"
#include "mesh_builder.h"

namespace embert::sim::render::mesh_recipe {

// a class's pair of colours: the body's and the accents'
struct ClassColors {
  Vec3 primary, accent;
};

// collects the parts of one class mesh
class Maker {
 public:
  Maker(absl::string_view name, ClassColors colors) : colors_(colors) {
    mesh_.class_name = std::string(name);
    mesh_.parts.reserve(8);  // parts are handed out by pointer
  }
  MeshPart* body() { return Part("body", PartMotion::kFixed, colors_.primary); }
  MeshPart* accent() { return Part("accent", PartMotion::kFixed, colors_.accent); }
  MeshPart* door() { return Part("door_panel", PartMotion::kHingeLeft, colors_.primary); }
  MeshPart* door_handle() { return Part("door_handle", PartMotion::kHingeLeft, colors_.accent); }
  MeshPart* drawer() { return Part("drawer_front", PartMotion::kSlideFront, colors_.primary); }
  MeshPart* drawer_handle() { return Part("drawer_handle", PartMotion::kSlideFront, colors_.accent); }
  MeshPart* lid() { return Part("lid_panel", PartMotion::kHingeBack, colors_.accent); }
  ClassMesh Take() {
    ClassMesh out = std::move(mesh_);
    std::erase_if(out.parts, [](const MeshPart& p) { return p.indices.empty(); });
    return out;
  }

 private:
  MeshPart* Part(const char* name, PartMotion motion, Vec3 color) {
    for (MeshPart& p : mesh_.parts) {
      if (p.name == name) return &p;
    }
    MeshPart part;
    part.name = name;
    part.motion = motion;
    part.color = color;
    mesh_.parts.push_back(std::move(part));
    return &mesh_.parts.back();
  }
  ClassColors colors_;
  ClassMesh mesh_;
};

// adds one class's parts to the maker, in the unit cube
using Recipe = std::function<void(Maker&)>;

// hollow cabinet-like body with a hinged door or a sliding drawer on the front
void Openable(Maker& m, bool drawer, float wall, float handle_y);
// a top on four legs, or a round top on a pedestal
void Table(Maker& m, float top, float leg, bool round);
// a round or square body with a neck
void Bottle(Maker& m, float body_h, float r, float neck_r, bool square);
// a handle along -x and a head along +x: 0 blade, 1 bowl, 2 tines, 3 club or brush
void Utensil(Maker& m, float handle_frac, float head_w, int head_kind);

// class name -> its recipe; built on first use, never freed
const std::map<std::string, Recipe>& Recipes();

}  // namespace embert::sim::render::mesh_recipe

#endif  // EMBERT_SIM_SRC_RENDER_CLASS_MESH_RECIPE_H_
