// Class meshes on disk: glTF 2 files written with assimp's exporter and read
// back with its importer. One file per class, `<ClassName>.gltf` (+ `.bin`),
// one node per part named after the part ("body", "accent", "door_panel",
// ...), so part motions survive the round trip. `manifest.txt` lists the
// classes, one per line, in class-index order.
#ifndef EMBERT_SIM_RENDER_ASSET_LIBRARY_H_
#define EMBERT_SIM_RENDER_ASSET_LIBRARY_H_

#include <map>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "embert/sim/render/class_mesh.h"

namespace embert::sim::render {

// Writes `mesh` to `path` (a .gltf file; the buffer goes next to it as .bin).
absl::Status ExportClassMesh(const ClassMesh& mesh, const std::string& path);

// Reads a class mesh written by ExportClassMesh. Fails with the path and
// assimp's reason on unreadable files, and names the node when a part has no
// triangles or no material colour.
absl::StatusOr<ClassMesh> ImportClassMesh(const std::string& path);

// Generates the meshes of `class_names` (index = colour index) plus the room
// shell pieces into `dir`, with its manifest.
absl::Status WriteAssetLibrary(const std::string& dir, const std::vector<std::string>& class_names);

// Every class mesh of an asset directory, by class name (shell pieces too).
class AssetLibrary {
 public:
  static absl::StatusOr<AssetLibrary> Load(const std::string& dir);
  // nullptr when the class has no mesh
  const ClassMesh* Find(const std::string& class_name) const;
  const std::map<std::string, ClassMesh>& meshes() const { return meshes_; }

 private:
  std::map<std::string, ClassMesh> meshes_;
};

// The asset directory the build generated (build tree), or $EMBERT_ASSET_DIR.
std::string DefaultAssetDir();

// The room shell pieces every library holds.
inline const char* const kShellPieces[] = {"Floor", "Wall", "Ceiling"};

}  // namespace embert::sim::render

#endif  // EMBERT_SIM_RENDER_ASSET_LIBRARY_H_
