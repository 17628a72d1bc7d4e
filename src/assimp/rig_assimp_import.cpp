#include "src/assimp/rig_assimp_import.h"

#include <cmath>
#include <cstring>

#include <algorithm>
#include <filesystem>
#include <map>
#include <memory>
#include <unordered_map>

#include <Eigen/SVD>
#include <assimp/IOStream.hpp>
#include <assimp/IOSystem.hpp>
#include <assimp/Importer.hpp>
#include <assimp/MemoryIOWrapper.h>
#include <assimp/config.h>
#include <assimp/material.h>
#include <assimp/metadata.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <fmt/format.h>

#include "src/bvh.h"  // PrintableForMessage
#include "src/gltf_check.h"  // the node and level limits every rig format shares
#include "src/gltf_model.h"  // LowerExtension
#include "src/io.h"
#include "src/rig_assimp.h"  // IsAssimpRigPath
#include "src/rig_gltf.h"  // NearestRotation

namespace bvhfit {
namespace {

namespace fs = std::filesystem;
using Mat4 = Eigen::Matrix4d;

Mat4 ToEigen(const aiMatrix4x4& m) {
  Mat4 out;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) out(r, c) = m[r][c];  // aiMatrix4x4 is row-major, column vectors
  }
  return out;
}

// An IOSystem for the files an importer asks for besides the rig itself: only regular
// files inside the rig's folder (links resolved), read whole through src/io.h; each one
// opened is recorded in *files. Everything else does not exist, as far as Assimp can tell.
class FolderIOSystem : public Assimp::IOSystem {
 public:
  FolderIOSystem(fs::path folder, std::vector<std::string>* files) : folder_(std::move(folder)), files_(files) {}

  bool Exists(const char* file) const override { return !Resolve(file).empty(); }
  char getOsSeparator() const override { return '/'; }
  Assimp::IOStream* Open(const char* file, const char* mode) override {
    if (mode == nullptr || std::strchr(mode, 'w') || std::strchr(mode, 'a') || std::strchr(mode, '+')) return nullptr;
    const std::string path = Resolve(file);
    if (path.empty()) return nullptr;
    FileBytes bytes;
    if (!ReadFileBytes(path, &bytes).ok()) return nullptr;
    auto* data = new uint8_t[bytes.size > 0 ? bytes.size : 1];
    if (bytes.size > 0) std::memcpy(data, bytes.data.get(), bytes.size);
    if (std::find(files_->begin(), files_->end(), path) == files_->end()) files_->push_back(path);
    return new Assimp::MemoryIOStream(data, bytes.size, /*own=*/true);
  }
  void Close(Assimp::IOStream* stream) override { delete stream; }

 private:
  std::string Resolve(const char* file) const {
    if (file == nullptr || *file == '\0') return "";
    std::error_code ec;
    fs::path p(file);
    if (p.is_relative()) p = folder_ / p;
    const fs::path real = fs::canonical(p, ec);
    if (ec) return "";
    const fs::path rel = real.lexically_relative(folder_);
    if (rel.empty() || *rel.begin() == "..") return "";
    if (!CheckInputFile(real.string()).ok()) return "";
    return real.string();
  }
  fs::path folder_;
  std::vector<std::string>* files_;
};

// What the importer keeps for us: pivots folded into their models, triangles, at most 4
// weights a vertex, and Assimp's own structure check.
constexpr unsigned kImportFlags = aiProcess_Triangulate | aiProcess_LimitBoneWeights | aiProcess_ValidateDataStructure;

// Reads `path` with Assimp into `importer`. Errors name the file and give Assimp's message.
Status Import(const std::string& path, Assimp::Importer* importer, std::vector<std::string>* files,
              const aiScene** scene) {
  if (!IsAssimpRigPath(path)) return Status::Error(fmt::format("{}: not a format read through Assimp", path));
  FileBytes bytes;
  if (Status s = ReadFileBytes(path, &bytes); !s) return s;
  if (bytes.size == 0) return Status::Error(fmt::format("{}: the file is empty; expected a rig", path));
  std::error_code ec;
  const fs::path folder = fs::canonical(fs::absolute(path, ec).parent_path(), ec);
  if (ec) return Status::Error(fmt::format("{}: cannot resolve the rig's folder: {}", path, ec.message()));
  importer->SetIOHandler(new FolderIOSystem(folder, files));
  importer->SetPropertyBool(AI_CONFIG_IMPORT_FBX_PRESERVE_PIVOTS, false);
  importer->SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_ANIMATIONS, false);
  // A bone that weights no vertex is still one of the skin's joints (as in glTF).
  importer->SetPropertyBool(AI_CONFIG_IMPORT_REMOVE_EMPTY_BONES, false);
  importer->SetPropertyInteger(AI_CONFIG_PP_LBW_MAX_WEIGHTS, 4);
  const std::string hint = LowerExtension(path).substr(1);
  *scene = importer->ReadFileFromMemory(bytes.data.get(), bytes.size, kImportFlags, hint.c_str());
  if (*scene == nullptr || (*scene)->mRootNode == nullptr) {
    const char* why = importer->GetErrorString();
    return Status::Error(fmt::format("{}: Assimp could not read the file: {}", path,
                                     why && *why ? PrintableForMessage(why, 300) : std::string("no scene")));
  }
  return Status::Ok();
}

template <typename T>
bool MetaNumber(const aiMetadata* meta, const char* key, T* out) {
  if (meta == nullptr) return false;
  if (meta->Get(key, *out)) return true;
  double d;
  float f;
  int32_t i;
  if (meta->Get(key, d)) return *out = static_cast<T>(d), true;
  if (meta->Get(key, f)) return *out = static_cast<T>(f), true;
  if (meta->Get(key, i)) return *out = static_cast<T>(i), true;
  return false;
}

// FBX GlobalSettings as a matrix taking file coordinates to Y-up metres: rows are the file's
// right (CoordAxis), up (UpAxis) and front (FrontAxis) axes with their signs, scaled by
// UnitScaleFactor (cm per unit) / 100. Identity for other formats (COLLADA's unit and up
// axis Assimp applies itself) and when the file declares nothing.
Mat4 WorldFromFile(const std::string& path, const aiScene& scene, std::vector<std::string>* warnings) {
  Mat4 m = Mat4::Identity();
  if (LowerExtension(path) != ".fbx") return m;
  const aiMetadata* meta = scene.mMetaData;
  double unit_cm = 1.0;
  if (MetaNumber(meta, "UnitScaleFactor", &unit_cm)) {
    if (!(unit_cm > 0) || !std::isfinite(unit_cm)) {
      warnings->push_back(fmt::format("{}: UnitScaleFactor {} is not a positive number; taken as 1 (cm)", path, unit_cm));
      unit_cm = 1.0;
    }
  }
  int up = 1, up_sign = 1, front = 2, front_sign = 1, coord = 0, coord_sign = 1;
  MetaNumber(meta, "UpAxis", &up);
  MetaNumber(meta, "UpAxisSign", &up_sign);
  MetaNumber(meta, "FrontAxis", &front);
  MetaNumber(meta, "FrontAxisSign", &front_sign);
  MetaNumber(meta, "CoordAxis", &coord);
  MetaNumber(meta, "CoordAxisSign", &coord_sign);
  Mat3 axes = Mat3::Zero();
  const bool valid = up >= 0 && up < 3 && front >= 0 && front < 3 && coord >= 0 && coord < 3 && up != front &&
                     up != coord && front != coord;
  if (valid) {
    axes(0, coord) = coord_sign < 0 ? -1 : 1;
    axes(1, up) = up_sign < 0 ? -1 : 1;
    axes(2, front) = front_sign < 0 ? -1 : 1;
  }
  if (!valid || axes.determinant() < 0) {
    warnings->push_back(fmt::format("{}: the axes the file declares (UpAxis {} {}, FrontAxis {} {}, CoordAxis {} {}) "
                                    "are not a right-handed frame; the file's axes are used as they are",
                                    path, up, up_sign, front, front_sign, coord, coord_sign));
    axes = Mat3::Identity();
  }
  m.topLeftCorner<3, 3>() = axes * (unit_cm / 100.0);
  return m;
}

// The scene's nodes flattened parents first (depth-first, children in file order).
struct FlatNodes {
  std::vector<const aiNode*> node;
  std::vector<int> parent;
  std::vector<int> level;  // a root is level 1
  std::unordered_map<const aiNode*, int> index;
};
Status Flatten(const std::string& path, const aiScene& scene, FlatNodes* out) {
  std::vector<std::pair<const aiNode*, int>> stack = {{scene.mRootNode, kNoParent}};
  while (!stack.empty()) {
    const auto [n, parent] = stack.back();
    stack.pop_back();
    if (out->index.count(n)) return Status::Error(fmt::format("{}: a node appears twice in the hierarchy", path));
    const int i = static_cast<int>(out->node.size());
    if (i >= kMaxGltfNodes) {
      return Status::Error(fmt::format("{}: more than {} nodes; expected at most {} (the rig limit)", path, kMaxGltfNodes,
                                       kMaxGltfNodes));
    }
    out->index[n] = i;
    out->node.push_back(n);
    out->parent.push_back(parent);
    out->level.push_back(parent == kNoParent ? 1 : out->level[parent] + 1);
    if (out->level[i] > kMaxGltfLevels) {
      return Status::Error(fmt::format("{}: node '{}' is {} levels below the root; expected at most {} (the rig limit)",
                                       path, PrintableForMessage(n->mName.C_Str()), out->level[i], kMaxGltfLevels));
    }
    for (unsigned c = n->mNumChildren; c-- > 0;) {
      if (n->mChildren[c] != nullptr) stack.emplace_back(n->mChildren[c], i);
    }
  }
  return Status::Ok();
}

struct Skin {
  std::vector<int> meshes;  // scene mesh indices
  std::vector<int> top_bones;
  int bones = 0;
};

struct SceneSkins {
  std::vector<std::vector<int>> bone_nodes;      // per mesh: node of each of its bones (-1: no such node)
  std::vector<int> mesh_node;                    // per mesh: the first node that shows it (-1: none)
  std::vector<Skin> skins;
};

// Per mesh, the first node that shows it (-1: none).
std::vector<int> FirstNodeOfMesh(const aiScene& scene, const FlatNodes& flat) {
  std::vector<int> mesh_node(scene.mNumMeshes, -1);
  for (size_t i = 0; i < flat.node.size(); ++i) {
    for (unsigned k = 0; k < flat.node[i]->mNumMeshes; ++k) {
      const unsigned m = flat.node[i]->mMeshes[k];
      if (m < scene.mNumMeshes && mesh_node[m] < 0) mesh_node[m] = static_cast<int>(i);
    }
  }
  return mesh_node;
}

// Per mesh, the node each of its bones names (the first node of that name; -1 and a
// warning when none has it).
std::vector<std::vector<int>> NodesOfBones(const std::string& path, const aiScene& scene, const FlatNodes& flat,
                                           std::vector<std::string>* warnings) {
  std::unordered_map<std::string, int> node_of_name;
  for (int i = static_cast<int>(flat.node.size()); i-- > 0;) node_of_name[flat.node[i]->mName.C_Str()] = i;
  std::vector<std::vector<int>> bone_nodes(scene.mNumMeshes);
  for (unsigned m = 0; m < scene.mNumMeshes; ++m) {
    const aiMesh* mesh = scene.mMeshes[m];
    for (unsigned b = 0; b < mesh->mNumBones; ++b) {
      const auto it = node_of_name.find(mesh->mBones[b]->mName.C_Str());
      if (it == node_of_name.end()) {
        warnings->push_back(fmt::format("{}: mesh {} ('{}'): bone '{}' names no node; its weights are ignored", path, m,
                                        PrintableForMessage(mesh->mName.C_Str()),
                                        PrintableForMessage(mesh->mBones[b]->mName.C_Str())));
      }
      bone_nodes[m].push_back(it == node_of_name.end() ? -1 : it->second);
    }
  }
  return bone_nodes;
}

// The top-most bone at or above each node (-1: none); parents come first.
std::vector<int> TopBoneOfNodes(const FlatNodes& flat, const std::vector<std::vector<int>>& bone_nodes) {
  const int num_nodes = static_cast<int>(flat.node.size());
  std::vector<bool> is_bone(num_nodes, false);
  for (const std::vector<int>& nodes : bone_nodes) {
    for (int node : nodes) {
      if (node >= 0) is_bone[node] = true;
    }
  }
  std::vector<int> top(num_nodes, -1);
  for (int i = 0; i < num_nodes; ++i) {
    const int p = flat.parent[i];
    top[i] = p != kNoParent && top[p] >= 0 ? top[p] : (is_bone[i] ? i : -1);
  }
  return top;
}

// Puts mesh `m`, whose bones hang under `tops`, into a skin: every skin these tops already
// belong to is merged into the first one (a new skin when none).
void AddMeshToSkins(int m, const std::vector<int>& tops, std::map<int, int>* skin_of_top, std::vector<Skin>* skins) {
  int target = -1;
  for (int t : tops) {
    const auto it = skin_of_top->find(t);
    if (it != skin_of_top->end() && (target < 0 || it->second < target)) target = it->second;
  }
  if (target < 0) {
    target = static_cast<int>(skins->size());
    skins->emplace_back();
  }
  for (int t : tops) {
    const auto it = skin_of_top->find(t);
    if (it != skin_of_top->end() && it->second != target) {
      Skin& from = (*skins)[it->second];
      Skin& to = (*skins)[target];
      to.meshes.insert(to.meshes.end(), from.meshes.begin(), from.meshes.end());
      for (int ft : from.top_bones) {
        to.top_bones.push_back(ft);
        (*skin_of_top)[ft] = target;
      }
      from = Skin();
    }
    if (!skin_of_top->count(t)) {
      (*skin_of_top)[t] = target;
      (*skins)[target].top_bones.push_back(t);
    }
  }
  (*skins)[target].meshes.push_back(m);
}

// Skins of the meshes: meshes whose bones share a top-most bone are one skin. Emptied
// (merged) skins are dropped; each counts its distinct bones; ordered by first mesh.
std::vector<Skin> GroupMeshesIntoSkins(const std::vector<std::vector<int>>& bone_nodes, const std::vector<int>& top) {
  std::vector<Skin> skins;
  std::map<int, int> skin_of_top;
  for (size_t m = 0; m < bone_nodes.size(); ++m) {
    std::vector<int> tops;
    for (int node : bone_nodes[m]) {
      if (node >= 0 && std::find(tops.begin(), tops.end(), top[node]) == tops.end()) tops.push_back(top[node]);
    }
    if (!tops.empty()) AddMeshToSkins(static_cast<int>(m), tops, &skin_of_top, &skins);
  }
  skins.erase(std::remove_if(skins.begin(), skins.end(), [](const Skin& s) { return s.meshes.empty(); }), skins.end());
  for (Skin& skin : skins) {
    std::sort(skin.meshes.begin(), skin.meshes.end());
    std::vector<bool> seen(top.size(), false);
    for (int m : skin.meshes) {
      for (int node : bone_nodes[m]) {
        if (node >= 0 && !seen[node]) seen[node] = true, ++skin.bones;
      }
    }
  }
  std::sort(skins.begin(), skins.end(), [](const Skin& a, const Skin& b) { return a.meshes[0] < b.meshes[0]; });
  return skins;
}

// Groups the skinned meshes into skins (see the header) and finds each bone's node.
SceneSkins FindSkins(const std::string& path, const aiScene& scene, const FlatNodes& flat,
                     std::vector<std::string>* warnings) {
  SceneSkins out;
  out.mesh_node = FirstNodeOfMesh(scene, flat);
  out.bone_nodes = NodesOfBones(path, scene, flat, warnings);
  out.skins = GroupMeshesIntoSkins(out.bone_nodes, TopBoneOfNodes(flat, out.bone_nodes));
  return out;
}

const char* DegenerateMatrix(const Mat4& m) {
  if (!m.allFinite()) return "is not finite";
  const Vec3 s = Eigen::JacobiSVD<Mat3>(m.block<3, 3>(0, 0)).singularValues();
  if (!(s[0] > 0) || s[2] <= 1e-9 * s[0]) return "is singular (it squashes a direction to nothing)";
  return nullptr;
}

std::array<float, 3> DiffuseColour(const aiScene& scene, const aiMesh& mesh) {
  std::array<float, 3> rgb = {0.8f, 0.8f, 0.8f};
  if (mesh.mMaterialIndex >= scene.mNumMaterials) return rgb;
  aiColor4D c;
  if (scene.mMaterials[mesh.mMaterialIndex]->Get(AI_MATKEY_BASE_COLOR, c) == aiReturn_SUCCESS ||
      scene.mMaterials[mesh.mMaterialIndex]->Get(AI_MATKEY_COLOR_DIFFUSE, c) == aiReturn_SUCCESS) {
    rgb = {std::clamp(c.r, 0.f, 1.f), std::clamp(c.g, 0.f, 1.f), std::clamp(c.b, 0.f, 1.f)};
  }
  return rgb;
}

// Appends the meshes of `skin` to *mesh: vertices placed in the bind world, weights per
// skeleton joint (the 4 largest, normalised), triangles.
void ReadSkinMesh(const aiScene& scene, const SceneSkins& skins, const Skin& skin, const std::vector<Mat4>& node_world,
                  const std::vector<int>& rig_of_node, RigMesh* mesh) {
  for (int m : skin.meshes) {
    const aiMesh& am = *scene.mMeshes[m];
    const int mesh_node = skins.mesh_node[m];
    if (mesh_node < 0 || am.mVertices == nullptr) continue;
    const Mat4& place = node_world[mesh_node];
    const int base = static_cast<int>(mesh->bind_world_positions.size());
    for (unsigned v = 0; v < am.mNumVertices; ++v) {
      const aiVector3D& p = am.mVertices[v];
      mesh->bind_world_positions.push_back((place * Eigen::Vector4d(p.x, p.y, p.z, 1.0)).head<3>());
    }
    std::vector<std::vector<std::pair<float, int>>> influences(am.mNumVertices);
    for (unsigned b = 0; b < am.mNumBones; ++b) {
      const int node = skins.bone_nodes[m][b];
      const int r = node >= 0 ? rig_of_node[node] : -1;
      if (r < 0) continue;
      const aiBone& bone = *am.mBones[b];
      for (unsigned w = 0; w < bone.mNumWeights; ++w) {
        const aiVertexWeight& vw = bone.mWeights[w];
        if (vw.mVertexId < am.mNumVertices && vw.mWeight > 0) influences[vw.mVertexId].emplace_back(vw.mWeight, r);
      }
    }
    for (auto& inf : influences) {
      std::sort(inf.begin(), inf.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
      std::array<int, 4> j = {0, 0, 0, 0};
      std::array<float, 4> w = {0, 0, 0, 0};
      float sum = 0;
      for (size_t k = 0; k < inf.size() && k < 4; ++k) {
        j[k] = inf[k].second;
        w[k] = inf[k].first;
        sum += w[k];
      }
      if (sum > 0) {
        for (float& x : w) x /= sum;
      }
      mesh->joints.push_back(j);
      mesh->weights.push_back(w);
    }
    const std::array<float, 3> rgb = DiffuseColour(scene, am);
    for (unsigned f = 0; f < am.mNumFaces; ++f) {
      const aiFace& face = am.mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines (Triangulate made the rest triangles)
      std::array<int, 3> tri;
      bool ok = true;
      for (int k = 0; k < 3; ++k) {
        ok = ok && face.mIndices[k] < am.mNumVertices;
        tri[k] = base + static_cast<int>(face.mIndices[k]);
      }
      if (!ok) continue;  // ValidateDataStructure refuses these; never index past the vertices
      mesh->triangles.push_back(tri);
      mesh->triangle_rgb.push_back(rgb);
    }
  }
}

std::string SkinLine(const FlatNodes& flat, const Skin& skin, int index) {
  std::string roots;
  for (int t : skin.top_bones) {
    if (!roots.empty()) roots += ", ";
    roots += PrintableForMessage(flat.node[t]->mName.C_Str());
  }
  return fmt::format("skin {}: {} bones, {} mesh(es), root {}", index, skin.bones, skin.meshes.size(), roots);
}

// Which skin is the character: the only one, or --skin N. Skins here are inferred (bones
// under one top bone), not declared as glTF declares them, so with several the user says
// which one it is.
Status ChooseSkin(const std::string& path, const std::vector<std::string>& skin_lines, int option_skin,
                  int* skin_index) {
  const int num_skins = static_cast<int>(skin_lines.size());
  std::string list;
  for (const std::string& line : skin_lines) list += "; " + line;
  if (option_skin >= num_skins) {
    return Status::Error(fmt::format("{}: --skin {} does not exist; the file has {} skin(s), 0..{}{}", path, option_skin,
                                     num_skins, num_skins - 1, list));
  }
  if (option_skin < 0 && num_skins > 1) {
    return Status::Error(fmt::format("{}: the file has {} skins; expected one, or pick one with --skin N{}", path,
                                     num_skins, list));
  }
  *skin_index = std::max(option_skin, 0);
  return Status::Ok();
}

// Per scene node, for one skin: whether it is one of the skin's bones, whether the rig
// keeps it (a bone or an ancestor of one), and its offset (inverse bind) matrix from the
// first of the skin's meshes that binds it and is shown by a node.
struct SkinBones {
  std::vector<bool> is_bone, keep;
  std::vector<Mat4> offset;
  std::vector<int> offset_mesh;  // the mesh `offset` is from; -1: none
};

SkinBones CollectSkinBones(const aiScene& scene, const SceneSkins& skins, const Skin& skin, const FlatNodes& flat) {
  const int num_nodes = static_cast<int>(flat.node.size());
  SkinBones out;
  out.is_bone.assign(num_nodes, false);
  out.keep.assign(num_nodes, false);
  out.offset.assign(num_nodes, Mat4::Identity());
  out.offset_mesh.assign(num_nodes, -1);
  for (int m : skin.meshes) {
    const aiMesh& mesh = *scene.mMeshes[m];
    for (unsigned b = 0; b < mesh.mNumBones; ++b) {
      const int node = skins.bone_nodes[m][b];
      if (node < 0) continue;
      if (out.offset_mesh[node] < 0 && skins.mesh_node[m] >= 0) {
        out.offset[node] = ToEigen(mesh.mBones[b]->mOffsetMatrix);
        out.offset_mesh[node] = m;
      }
      out.is_bone[node] = true;
      for (int a = node; a != kNoParent && !out.keep[a]; a = flat.parent[a]) out.keep[a] = true;
    }
  }
  return out;
}

// Every scene node's world matrix from the file's node transforms (parents come first).
std::vector<Mat4> NodeWorldMatrices(const FlatNodes& flat, const Mat4& world_from_file) {
  const int num_nodes = static_cast<int>(flat.node.size());
  std::vector<Mat4> node_world(num_nodes);
  for (int i = 0; i < num_nodes; ++i) {
    const Mat4 local = ToEigen(flat.node[i]->mTransformation);
    node_world[i] = flat.parent[i] == kNoParent ? Mat4(world_from_file * local) : Mat4(node_world[flat.parent[i]] * local);
  }
  return node_world;
}

// What the rig's joints are built from.
struct SceneRigInput {
  const std::string& path;
  const FlatNodes& flat;
  const SceneSkins& skins;
  const SkinBones& bones;
  const std::vector<Mat4>& node_world;  // per scene node
};

// Scene node i's bind world matrix (from its offset matrix; its rest where it has none)
// and rest world matrix (the bind, or its node transform under its kept parent's rest).
Status NodeBindAndRest(const SceneRigInput& in, int i, int rig_parent, const std::vector<Mat4>& rest_world,
                       RestSource rest_source, Mat4* bind, Mat4* rest) {
  const aiNode& node = *in.flat.node[i];
  const bool bound = in.bones.is_bone[i] && in.bones.offset_mesh[i] >= 0;
  if (bound) {
    const Mat4& offset = in.bones.offset[i];
    if (const char* problem = DegenerateMatrix(offset)) {
      return Status::Error(fmt::format("{}: bone '{}': its offset matrix (mesh {}) {}; expected an invertible bind "
                                       "transform", in.path, PrintableForMessage(node.mName.C_Str()),
                                       in.bones.offset_mesh[i], problem));
    }
    *bind = in.node_world[in.skins.mesh_node[in.bones.offset_mesh[i]]] * offset.inverse();
  }
  if (rest_source == RestSource::kBind && bound) {
    *rest = *bind;
  } else {
    *rest = rig_parent == kNoParent ? in.node_world[i] : Mat4(rest_world[rig_parent] * ToEigen(node.mTransformation));
  }
  if (const char* problem = DegenerateMatrix(*rest)) {
    return Status::Error(fmt::format("{}: node '{}': its rest world matrix {}; expected an invertible rest transform "
                                     "(--rest {})", in.path, PrintableForMessage(node.mName.C_Str()), problem,
                                     RestSourceName(rest_source)));
  }
  if (!bound) *bind = *rest;
  return Status::Ok();
}

// Adds the kept nodes to rig->skeleton in scene order, with their rest and skin-joint
// flags; `rig_of_node` maps scene nodes to joints (-1: not kept), `bind_world` is per
// joint. The skeleton takes the nearest rotation of each rest matrix and warns once
// about the scaled ones.
Status AddRigJoints(const SceneRigInput& in, Rig* rig, std::vector<int>* rig_of_node, std::vector<Mat4>* bind_world) {
  const int num_nodes = static_cast<int>(in.flat.node.size());
  rig_of_node->assign(num_nodes, -1);
  std::vector<Mat4> rest_world;  // per rig joint
  std::vector<Transform> rigid_world;
  int scaled = 0;
  std::string first_scaled;
  double largest_deviation = 0.0;
  for (int i = 0; i < num_nodes; ++i) {
    if (!in.bones.keep[i]) continue;
    const aiNode& node = *in.flat.node[i];
    const int p = in.flat.parent[i] == kNoParent ? kNoParent : (*rig_of_node)[in.flat.parent[i]];
    Mat4 bind, rest;
    if (Status s = NodeBindAndRest(in, i, p, rest_world, rig->rest, &bind, &rest); !s) return s;
    double deviation = 0.0;
    Transform rigid;
    rigid.rotation = Quat(NearestRotation(rest.block<3, 3>(0, 0), &deviation)).normalized();
    rigid.translation = rest.block<3, 1>(0, 3);
    if (deviation > 1e-3) {
      if (scaled++ == 0) first_scaled = node.mName.C_Str();
      largest_deviation = std::max(largest_deviation, deviation);
    }
    std::string name = node.mName.C_Str();
    if (name.empty()) name = fmt::format("node_{}", i);
    (*rig_of_node)[i] = rig->skeleton.Add(name, p, p == kNoParent ? rigid : rigid_world[p].Inverse() * rigid);
    rigid_world.push_back(rigid);
    rig->is_skin_joint.push_back(in.bones.is_bone[i]);
    rig->gltf_rest_world_matrix.push_back(rest);
    rest_world.push_back(rest);
    bind_world->push_back(bind);
  }
  if (scaled > 0) {
    rig->warnings.push_back(fmt::format("{}: {} node(s) have scaled rest matrices (first '{}', scale off by up to "
                                        "{:.3g}); rotations orthonormalised, translations kept", in.path, scaled,
                                        PrintableForMessage(first_scaled), largest_deviation));
  }
  return Status::Ok();
}

}  // namespace

Status ReadAssimpRigScene(const std::string& path, aiScene** scene_out, Eigen::Matrix4d* world_from_file) {
  Assimp::Importer importer;
  std::vector<std::string> files, warnings;
  const aiScene* scene = nullptr;
  if (Status s = Import(path, &importer, &files, &scene); !s) return s;
  *world_from_file = WorldFromFile(path, *scene, &warnings);
  *scene_out = importer.GetOrphanedScene();
  return Status::Ok();
}

Status ImportAssimpRig(const std::string& path, const RigLoadOptions& options, Rig* out) {
  Rig rig;
  Assimp::Importer importer;
  const aiScene* scene = nullptr;
  if (Status s = Import(path, &importer, &rig.files, &scene); !s) return s;
  FlatNodes flat;
  if (Status s = Flatten(path, *scene, &flat); !s) return s;
  const SceneSkins skins = FindSkins(path, *scene, flat, &rig.warnings);
  if (skins.skins.empty()) {
    return Status::Error(fmt::format("{}: expected a skinned rig (a mesh with bones); Assimp read {} node(s) and {} "
                                     "mesh(es), none with bones", path, flat.node.size(), scene->mNumMeshes));
  }
  for (size_t k = 0; k < skins.skins.size(); ++k) rig.skins.push_back(SkinLine(flat, skins.skins[k], static_cast<int>(k)));
  int skin_index = 0;
  if (Status s = ChooseSkin(path, rig.skins, options.skin, &skin_index); !s) return s;
  const Skin& skin = skins.skins[skin_index];
  const SkinBones bones = CollectSkinBones(*scene, skins, skin, flat);
  const std::vector<Mat4> node_world = NodeWorldMatrices(flat, WorldFromFile(path, *scene, &rig.warnings));

  rig.path = path;
  rig.format = "assimp";
  rig.skin = skin_index;
  rig.rest = options.rest;
  std::vector<int> rig_of_node;
  std::vector<Mat4> bind_world;  // per rig joint
  if (Status s = AddRigJoints(SceneRigInput{path, flat, skins, bones, node_world}, &rig, &rig_of_node, &bind_world); !s) {
    return s;
  }
  auto mesh = std::make_shared<RigMesh>();
  mesh->bind_world_matrix = bind_world;
  ReadSkinMesh(*scene, skins, skin, node_world, rig_of_node, mesh.get());
  if (!mesh->triangles.empty()) rig.mesh = std::move(mesh);
  *out = std::move(rig);
  return Status::Ok();
}

}  // namespace bvhfit
