// Inside libbvhfit_assimp.so only (src/module.h): the Assimp importer behind
// src/rig_assimp.h's LoadAssimpRig, and the scene the .dae/.fbx writer
// (tools/app/assimp/) copies. Nothing outside the module includes this header.
#pragma once

#include <string>

#include "src/rig.h"

struct aiScene;

namespace bvhfit {

// What LoadAssimpRig does, with Assimp linked in (src/rig_assimp.h documents it).
Status ImportAssimpRig(const std::string& path, const RigLoadOptions& options, Rig* out);

// The scene of an Assimp rig, read as ImportAssimpRig reads it (same checks, same import
// settings, so node names and transforms match the Rig). The caller owns *scene
// (`delete`); *world_from_file gets the unit/up-axis matrix ImportAssimpRig applied at the
// root (column-major 4x4).
Status ReadAssimpRigScene(const std::string& path, aiScene** scene, Eigen::Matrix4d* world_from_file);

}  // namespace bvhfit
