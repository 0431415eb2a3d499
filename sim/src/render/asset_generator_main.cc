// embert-render-assets DIR: writes the class meshes of the ALFRED class table
// and the room shell pieces into DIR (run by the build; deterministic).
#include <cstdio>
#include <string>
#include <vector>

#include "embert/sim/object_class.h"
#include "embert/sim/render/asset_library.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUTPUT_DIR\n", argv[0]);
    return 2;
  }
  // index i of the list is the colour index: class i + 1 of the table
  std::vector<std::string> names;
  for (int c = 1; c < embert::sim::kNumObjectClasses; ++c) {
    names.emplace_back(embert::sim::ClassName(static_cast<embert::sim::ObjectClass>(c)));
  }
  absl::Status s = embert::sim::render::WriteAssetLibrary(argv[1], names);
  if (!s.ok()) {
    std::fprintf(stderr, "embert-render-assets: %s\n", std::string(s.message()).c_str());
    return 1;
  }
  return 0;
}
