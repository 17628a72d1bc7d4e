// The executable's side of Assimp rigs: which files go there, and the call into
// libbvhfit_assimp.so (src/assimp/ holds the reader itself).
#include "src/rig_assimp.h"

#include <algorithm>
#include <iterator>

#include "src/gltf_model.h"  // LowerExtension

namespace bvhfit {
namespace {

// Extensions whose Assimp importers read bones (skinned meshes). glTF goes to tinygltf.
constexpr const char* kAssimpRigExtensions[] = {".fbx", ".dae", ".zae", ".x",   ".md5mesh", ".smd", ".ms3d",
                                                ".b3d", ".iqm", ".ogex", ".ase", ".pmx",     ".assbin"};

}  // namespace

bool IsAssimpRigPath(const std::string& path) {
  const std::string ext = LowerExtension(path);
  return std::find_if(std::begin(kAssimpRigExtensions), std::end(kAssimpRigExtensions),
                      [&](const char* e) { return ext == e; }) != std::end(kAssimpRigExtensions);
}

Status LoadAssimpRig(const std::string& path, const RigLoadOptions& options, Rig* out) {
  const void* table = nullptr;
  if (Status s = LoadModuleTable(kAssimpModuleFile, kAssimpRigFactory, sizeof(AssimpRigModule),
                                 path + ": reading this rig through Assimp", &table);
      !s) {
    return s;
  }
  return static_cast<const AssimpRigModule*>(table)->load_rig(path, options, out);
}

}  // namespace bvhfit
