#include "embert/sim/render/asset_library.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>
#include <string>

#include "embert/sim/object_class.h"
#include "embert/sim/render/class_mesh.h"
#include "gtest/gtest.h"

namespace embert::sim::render {
namespace {

std::string TempDir(const char* name) {
  auto dir = std::filesystem::temp_directory_path() / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

// the part's triangles as sorted corner positions (rounded to 1e-5)
std::multiset<std::array<int64_t, 9>> Triangles(const MeshPart& p) {
  std::multiset<std::array<int64_t, 9>> out;
  for (size_t t = 0; t + 2 < p.indices.size(); t += 3) {
    std::array<std::array<int64_t, 3>, 3> corners;
    for (int c = 0; c < 3; ++c) {
      for (int k = 0; k < 3; ++k) {
        corners[c][k] = std::llround(p.positions[3 * p.indices[t + c] + k] * 1e5);
      }
    }
    std::sort(corners.begin(), corners.end());
    std::array<int64_t, 9> flat;
    for (int c = 0; c < 3; ++c) {
      for (int k = 0; k < 3; ++k) flat[3 * c + k] = corners[c][k];
    }
    out.insert(flat);
  }
  return out;
}

TEST(ClassMesh, EveryClassHasTrianglesAndDistinctColours) {
  std::set<std::array<float, 6>> colour_pairs;
  for (int c = 1; c < kNumObjectClasses; ++c) {
    const char* name = ClassName(static_cast<ObjectClass>(c));
    ClassMesh mesh = BuildClassMesh(name, c - 1);
    ASSERT_FALSE(mesh.parts.empty()) << name;
    std::array<float, 6> pair = {
        mesh.parts[0].color[0], mesh.parts[0].color[1], mesh.parts[0].color[2], 0, 0, 0};
    for (const MeshPart& p : mesh.parts) {
      EXPECT_EQ(p.positions.size(), p.normals.size()) << name << "/" << p.name;
      EXPECT_EQ(p.indices.size() % 3, 0u);
      for (uint32_t i : p.indices) ASSERT_LT(i, p.positions.size() / 3) << name;
      if (p.color != mesh.parts[0].color) {
        pair[3] = p.color[0];
        pair[4] = p.color[1];
        pair[5] = p.color[2];
      }
    }
    EXPECT_TRUE(colour_pairs.insert(pair).second) << name << " repeats a colour pair";
  }
}

TEST(ClassMesh, OpenableReceptaclesHaveMovingParts) {
  for (const char* name : {"Fridge", "Microwave", "Cabinet", "Safe"}) {
    ClassMesh mesh = BuildClassMesh(name, 0);
    bool door = false;
    for (const MeshPart& p : mesh.parts) door |= p.motion == PartMotion::kHingeLeft;
    EXPECT_TRUE(door) << name;
  }
  bool drawer = false;
  for (const MeshPart& p : BuildClassMesh("Drawer", 0).parts) {
    drawer |= p.motion == PartMotion::kSlideFront;
  }
  EXPECT_TRUE(drawer);
}

TEST(ClassMesh, Deterministic) {
  ClassMesh a = BuildClassMesh("Mug", 7), b = BuildClassMesh("Mug", 7);
  ASSERT_EQ(a.parts.size(), b.parts.size());
  for (size_t i = 0; i < a.parts.size(); ++i) {
    EXPECT_EQ(a.parts[i].positions, b.parts[i].positions);
    EXPECT_EQ(a.parts[i].indices, b.parts[i].indices);
  }
}

TEST(AssetLibrary, ExportImportRoundTripKeepsNodesGeometryAndColour) {
  const std::string dir = TempDir("embert_asset_roundtrip");
  for (const char* name : {"Fridge", "Drawer", "Laptop", "Apple", "Knife"}) {
    const ClassMesh original = BuildClassMesh(name, 11);
    const std::string path = dir + "/" + name + ".gltf";
    ASSERT_TRUE(ExportClassMesh(original, path).ok()) << name;
    absl::StatusOr<ClassMesh> back = ImportClassMesh(path);
    ASSERT_TRUE(back.ok()) << back.status();
    ASSERT_EQ(back->parts.size(), original.parts.size()) << name;
    for (size_t i = 0; i < original.parts.size(); ++i) {
      const MeshPart& a = original.parts[i];
      const MeshPart& b = back->parts[i];
      EXPECT_EQ(b.name, a.name);
      EXPECT_EQ(b.motion, a.motion) << a.name;
      // the exporter may merge duplicate vertices: compare the triangles
      EXPECT_EQ(Triangles(b), Triangles(a)) << a.name;
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(b.color[k], a.color[k], 1e-6f);
    }
  }
}

TEST(AssetLibrary, MissingOrBrokenFilesAreErrors) {
  const std::string dir = TempDir("embert_asset_broken");
  EXPECT_EQ(AssetLibrary::Load(dir).status().code(), absl::StatusCode::kNotFound);
  EXPECT_FALSE(ImportClassMesh(dir + "/Nothing.gltf").ok());
  {
    std::FILE* f = std::fopen((dir + "/Bad.gltf").c_str(), "w");
    std::fputs("{\"asset\": {\"version\": \"2.0\"}, \"nodes\": [", f);
    std::fclose(f);
  }
  EXPECT_FALSE(ImportClassMesh(dir + "/Bad.gltf").ok());
}

TEST(AssetLibrary, BuildTreeLibraryHasEveryClassAndTheShell) {
  absl::StatusOr<AssetLibrary> lib = AssetLibrary::Load(DefaultAssetDir());
  ASSERT_TRUE(lib.ok()) << lib.status();
  for (int c = 1; c < kNumObjectClasses; ++c) {
    EXPECT_NE(lib->Find(ClassName(static_cast<ObjectClass>(c))), nullptr);
  }
  for (const char* piece : kShellPieces) EXPECT_NE(lib->Find(piece), nullptr);
}

}  // namespace
}  // namespace embert::sim::render
