// Procedural meshes, one per ALFRED object or receptacle class, in the unit
// cube [-0.5, 0.5]^3 with the front towards local +z. Each class differs from
// the others in shape and in its pair of colours. Openable classes carry their
// door, drawer front or lid as a separate part so it can move.
#ifndef EMBERT_SIM_RENDER_CLASS_MESH_H_
#define EMBERT_SIM_RENDER_CLASS_MESH_H_

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/strings/string_view.h"

namespace embert::sim::render {

// How a part moves with RenderInstance::open_fraction. The kind is also the
// part's node name prefix in the asset file, so it survives export/import.
enum class PartMotion {
  kFixed,       // node "body..." or "accent..."
  kHingeLeft,   // node "door...": turns up to 90 deg about the front-left vertical edge
  kSlideFront,  // node "drawer...": slides out along +z
  kHingeBack,   // node "lid...": turns up to 100 deg about the top-back edge
};

struct MeshPart {
  std::string name;  // node name; its prefix gives the motion
  PartMotion motion = PartMotion::kFixed;
  std::vector<float> positions;            // [n, 3]
  std::vector<float> normals;              // [n, 3], unit length
  std::vector<uint32_t> indices;           // [t, 3] triangles
  std::array<float, 3> color = {1, 1, 1};  // linear rgb in [0, 1]
};

struct ClassMesh {
  std::string class_name;
  std::vector<MeshPart> parts;
};

// Builds the mesh of `class_name`; `class_index` picks its colours so that
// classes of one table never share a colour pair. Unknown names get a generic
// shape derived from the name. Deterministic.
ClassMesh BuildClassMesh(absl::string_view class_name, int class_index);

// Room shell pieces: "Floor", "Wall", "Ceiling" (unit boxes in neutral
// colours); handle 0 keeps them out of the instance buffer.
ClassMesh BuildShellMesh(absl::string_view piece);

// The motion encoded by a node name ("door_0" -> kHingeLeft).
PartMotion MotionFromNodeName(absl::string_view node_name);

}  // namespace embert::sim::render

#endif  // EMBERT_SIM_RENDER_CLASS_MESH_H_
