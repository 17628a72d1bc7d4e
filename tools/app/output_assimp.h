// The retargeted motion written into a copy of an Assimp rig's scene with Assimp's
// exporters (tools/app/output.cpp dispatches here):
//   .dae  COLLADA ("collada" exporter)
//   .fbx  binary FBX 7.5 ("fbx" exporter; the nested-record terminators Assimp 5.2's
//         binary writer leaves out, assimp issue 4686, are put back, so the file is
//         well-formed binary FBX, with the empty References and AnimationLayer scopes;
//         and its key times, which it truncates to whole seconds, assimp issues 4556 and
//         5711, are rewritten as frame * frame time)
// The scene is read again exactly as the rig loader reads it (src/rig_assimp.h), meshes,
// skins and materials kept, plus one animation named `animation_name`: per animated node
// (every skin joint, and any other node the motion moves) one key per frame of position,
// rotation and scale, the node's file-space local transform A_parent^-1 * A_node with
// A = world_rigid(frame) * rest_world_rigid^-1 * rest_world_matrix, as for glTF output.
// Key times in seconds (mTicksPerSecond 1), one key per frame.
// Assimp 5.2's glTF 2 binary exporter crashes on skinned scenes and its .x exporter drops
// bones, so neither is offered; glTF rigs write .gltf/.glb through tinygltf.
#pragma once

#include <string>

#include "cfg/apply.h"
#include "src/module.h"
#include "src/rig.h"
#include "src/rig_assimp.h"  // kAssimpModuleFile
#include "src/status.h"

namespace bvhfit::app {

// True for the extensions above (any case).
bool IsAssimpOutputPath(const std::string& path);

// Needs an Assimp rig (rig.format "assimp"). Errors name the output; nothing is written.
// Assimp runs in libbvhfit_assimp.so (src/module.h), loaded on the first call; the
// checks above come first, so a glTF rig's refusal never loads it.
Status WriteAssimpMotion(const std::string& out_path, const Rig& rig, const TargetMotion& motion,
                         const std::string& animation_name);

// Assimp 5.2's binary FBX writer omits the null record that must close every node with
// children (and the top level). Rewrites `fbx` with them, end offsets recomputed; a file
// that has them already comes back unchanged. Errors say where the structure is broken.
Status RepairFbxNullRecords(const std::string& fbx, std::string* out);

// The writer's side of libbvhfit_assimp.so (factory kAssimpOutputFactory):
// tools/app/assimp/output_assimp_export.h's ExportAssimpMotion.
struct AssimpOutputModule {
  ModuleAbi abi;
  Status (*export_motion)(const std::string& out_path, const char* exporter_name, const Rig& rig,
                          const TargetMotion& motion, const std::string& animation_name, std::string* bytes);
};
constexpr const char* kAssimpOutputFactory = "bvhfit_assimp_output_module";

}  // namespace bvhfit::app
