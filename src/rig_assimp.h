// Target rigs read through Assimp: .fbx (binary and ASCII), .dae, .x and the other skinned
// formats Debian's Assimp 5.2 reads (IsAssimpRigPath). Assimp's headers stay in
// src/assimp/ and tools/app/assimp/ (the module's sources).
//
// Assimp itself is loaded only by a command that reads such a rig: the reader lives in the
// module libbvhfit_assimp.so (src/assimp/, src/module.h), behind LoadAssimpRig.
//
// Reading: the file's bytes are read through src/io.h (regular files, bounded) and given
// to Assimp from memory; any other file an importer asks for (an .md5anim, a texture) is
// opened only when it is a regular file inside the rig's folder, and listed in
// Rig::files. FBX pivot helpers are not made (AI_CONFIG_IMPORT_FBX_PRESERVE_PIVOTS off),
// so each FBX model is one node.
//
// A skin: Assimp has none, only meshes with bones. Meshes whose bones hang under the same
// top-most bone (the highest bone among a bone's ancestors) form one skin, so a body split
// into several meshes (one per material) is one skin and two characters are two. Skins are
// numbered by their first mesh. A file with several needs --skin N (the error lists them).
//
// Skeleton: the skin's bones plus every ancestor of them up to Assimp's root node, in
// depth-first order (children in file order), as for glTF (src/rig.h). World frame: the
// file's frame with its declared units and up axis applied: FBX's GlobalSettings
// (UnitScaleFactor, cm per unit, to metres; UpAxis/FrontAxis/CoordAxis to Y-up) fold into
// the root; COLLADA's <unit> and <up_axis> are applied by Assimp itself.
// Rest (--rest bind): a bone's world is mesh_node_world * offset^-1 (Assimp's offset
// matrix maps the mesh's space to the bone's at bind time), from the first mesh of the
// skin that uses the bone; other nodes (and every node with --rest node) take their node
// transforms. Scale is dropped as for glTF (nearest rotation, translation kept), the full
// matrix kept in Rig::gltf_rest_world_matrix.
#pragma once

#include <cstddef>
#include <string>

#include "src/module.h"
#include "src/rig.h"

namespace bvhfit {

// True for the extensions routed to Assimp (any case).
bool IsAssimpRigPath(const std::string& path);

// Loads libbvhfit_assimp.so on first use (src/module.h) and reads the rig there; a module
// that cannot be loaded is an error naming `path`, the module paths and dlerror()'s reasons.
Status LoadAssimpRig(const std::string& path, const RigLoadOptions& options, Rig* out);

// The rig reader's side of libbvhfit_assimp.so (factory kAssimpRigFactory). The scene itself
// (src/assimp/rig_assimp_import.h ReadAssimpRigScene) never leaves the module: the writer
// that needs it (tools/app/output_assimp.h) lives there too.
struct AssimpRigModule {
  ModuleAbi abi;
  Status (*load_rig)(const std::string& path, const RigLoadOptions& options, Rig* out);
};
constexpr const char* kAssimpModuleFile = "libbvhfit_assimp.so";
constexpr const char* kAssimpRigFactory = "bvhfit_assimp_rig_module";

}  // namespace bvhfit
