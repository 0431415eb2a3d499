#include "embert/sim/render/asset_library.h"

#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>

#include "absl/strings/str_cat.h"

namespace embert::sim::render {
namespace {

// builds an assimp scene that owns copies of the mesh data
std::unique_ptr<aiScene> ToAssimp(const ClassMesh& mesh) {
  auto scene = std::make_unique<aiScene>();
  const auto n = static_cast<unsigned>(mesh.parts.size());
  scene->mRootNode = new aiNode(mesh.class_name);
  scene->mRootNode->mNumChildren = n;
  scene->mRootNode->mChildren = new aiNode*[n];
  scene->mNumMeshes = n;
  scene->mMeshes = new aiMesh*[n];
  scene->mNumMaterials = n;
  scene->mMaterials = new aiMaterial*[n];
  for (unsigned i = 0; i < n; ++i) {
    const MeshPart& part = mesh.parts[i];
    auto* m = new aiMesh();
    m->mName = part.name;
    m->mMaterialIndex = i;
    m->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
    m->mNumVertices = static_cast<unsigned>(part.positions.size() / 3);
    m->mVertices = new aiVector3D[m->mNumVertices];
    m->mNormals = new aiVector3D[m->mNumVertices];
    for (unsigned v = 0; v < m->mNumVertices; ++v) {
      m->mVertices[v] =
          aiVector3D(part.positions[3 * v], part.positions[3 * v + 1], part.positions[3 * v + 2]);
      m->mNormals[v] = aiVector3D(part.normals[3 * v], part.normals[3 * v + 1], part.normals[3 * v + 2]);
    }
    m->mNumFaces = static_cast<unsigned>(part.indices.size() / 3);
    m->mFaces = new aiFace[m->mNumFaces];
    for (unsigned f = 0; f < m->mNumFaces; ++f) {
      m->mFaces[f].mNumIndices = 3;
      m->mFaces[f].mIndices =
          new unsigned[3]{part.indices[3 * f], part.indices[3 * f + 1], part.indices[3 * f + 2]};
    }
    scene->mMeshes[i] = m;
    auto* mat = new aiMaterial();
    const aiString mat_name(absl::StrCat(mesh.class_name, "_", part.name));
    mat->AddProperty(&mat_name, AI_MATKEY_NAME);
    const aiColor4D color(part.color[0], part.color[1], part.color[2], 1.0f);
    mat->AddProperty(&color, 1, AI_MATKEY_BASE_COLOR);
    mat->AddProperty(&color, 1, AI_MATKEY_COLOR_DIFFUSE);
    scene->mMaterials[i] = mat;
    auto* node = new aiNode(part.name);
    node->mParent = scene->mRootNode;
    node->mNumMeshes = 1;
    node->mMeshes = new unsigned[1]{i};
    scene->mRootNode->mChildren[i] = node;
  }
  return scene;
}

absl::Status ReadNode(const aiScene* scene, const aiNode* node, const std::string& path, ClassMesh* out) {
  for (unsigned k = 0; k < node->mNumMeshes; ++k) {
    const aiMesh* m = scene->mMeshes[node->mMeshes[k]];
    MeshPart part;
    part.name = node->mName.C_Str();
    part.motion = MotionFromNodeName(part.name);
    if (m->mNumFaces == 0 || m->mNormals == nullptr) {
      return absl::DataLossError(
          absl::StrCat(path, ": node '", part.name, "' has no triangles or no normals"));
    }
    aiColor4D color;
    const aiMaterial* mat = scene->mMaterials[m->mMaterialIndex];
    if (mat->Get(AI_MATKEY_BASE_COLOR, color) != AI_SUCCESS &&
        mat->Get(AI_MATKEY_COLOR_DIFFUSE, color) != AI_SUCCESS) {
      return absl::DataLossError(absl::StrCat(path, ": node '", part.name, "' has no material colour"));
    }
    part.color = {color.r, color.g, color.b};
    // the node transform is applied so the part sits where it was exported
    const aiMatrix4x4& t = node->mTransformation;
    const aiMatrix3x3 r(t);
    for (unsigned v = 0; v < m->mNumVertices; ++v) {
      const aiVector3D p = t * m->mVertices[v];
      aiVector3D n = r * m->mNormals[v];
      n.Normalize();
      part.positions.insert(part.positions.end(), {p.x, p.y, p.z});
      part.normals.insert(part.normals.end(), {n.x, n.y, n.z});
    }
    for (unsigned f = 0; f < m->mNumFaces; ++f) {
      if (m->mFaces[f].mNumIndices != 3) continue;
      part.indices.insert(part.indices.end(),
                          {m->mFaces[f].mIndices[0], m->mFaces[f].mIndices[1], m->mFaces[f].mIndices[2]});
    }
    out->parts.push_back(std::move(part));
  }
  for (unsigned c = 0; c < node->mNumChildren; ++c) {
    absl::Status s = ReadNode(scene, node->mChildren[c], path, out);
    if (!s.ok()) return s;
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status ExportClassMesh(const ClassMesh& mesh, const std::string& path) {
  if (mesh.parts.empty()) {
    return absl::InvalidArgumentError(absl::StrCat("class '", mesh.class_name, "': no parts"));
  }
  std::unique_ptr<aiScene> scene = ToAssimp(mesh);
  Assimp::Exporter exporter;
  if (exporter.Export(scene.get(), "gltf2", path) != AI_SUCCESS) {
    return absl::InternalError(absl::StrCat("export ", path, " as gltf2: ", exporter.GetErrorString()));
  }
  return absl::OkStatus();
}

absl::StatusOr<ClassMesh> ImportClassMesh(const std::string& path) {
  Assimp::Importer importer;
  // triangulate and validate only: no graph or mesh merging, which would
  // collapse the part nodes whose names carry the door motions
  const aiScene* scene = importer.ReadFile(path, aiProcess_Triangulate | aiProcess_ValidateDataStructure);
  if (scene == nullptr || scene->mRootNode == nullptr) {
    return absl::NotFoundError(absl::StrCat("import ", path, ": ", importer.GetErrorString()));
  }
  ClassMesh mesh;
  mesh.class_name = std::filesystem::path(path).stem().string();
  absl::Status s = ReadNode(scene, scene->mRootNode, path, &mesh);
  if (!s.ok()) return s;
  if (mesh.parts.empty()) {
    return absl::DataLossError(absl::StrCat(path, ": no mesh nodes"));
  }
  return mesh;
}

absl::Status WriteAssetLibrary(const std::string& dir, const std::vector<std::string>& class_names) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return absl::InternalError(absl::StrCat("create ", dir, ": ", ec.message()));
  std::ofstream manifest(dir + "/manifest.txt");
  for (size_t i = 0; i < class_names.size(); ++i) {
    absl::Status s = ExportClassMesh(BuildClassMesh(class_names[i], static_cast<int>(i)),
                                     absl::StrCat(dir, "/", class_names[i], ".gltf"));
    if (!s.ok()) return s;
    manifest << class_names[i] << "\n";
  }
  for (const char* piece : kShellPieces) {
    absl::Status s = ExportClassMesh(BuildShellMesh(piece), absl::StrCat(dir, "/", piece, ".gltf"));
    if (!s.ok()) return s;
    manifest << piece << "\n";
  }
  manifest.close();
  if (!manifest) return absl::InternalError(absl::StrCat("write ", dir, "/manifest.txt"));
  return absl::OkStatus();
}

absl::StatusOr<AssetLibrary> AssetLibrary::Load(const std::string& dir) {
  std::ifstream manifest(dir + "/manifest.txt");
  if (!manifest) {
    return absl::NotFoundError(
        absl::StrCat("asset dir ", dir,
                     ": no manifest.txt (build the embert_render_assets target, or set "
                     "EMBERT_ASSET_DIR)"));
  }
  AssetLibrary lib;
  std::string name;
  while (std::getline(manifest, name)) {
    if (name.empty()) continue;
    absl::StatusOr<ClassMesh> mesh = ImportClassMesh(absl::StrCat(dir, "/", name, ".gltf"));
    if (!mesh.ok()) return mesh.status();
    mesh->class_name = name;
    lib.meshes_[name] = std::move(*mesh);
  }
  return lib;
}

const ClassMesh* AssetLibrary::Find(const std::string& class_name) const {
  auto it = meshes_.find(class_name);
  return it == meshes_.end() ? nullptr : &it->second;
}

std::string DefaultAssetDir() {
  if (const char* env = std::getenv("EMBERT_ASSET_DIR"); env != nullptr && env[0] != '\0') {
    return env;
  }
#ifdef EMBERT_RENDER_ASSET_DIR
  return EMBERT_RENDER_ASSET_DIR;
#else
  return "assets";
#endif
}

}  // namespace embert::sim::render
