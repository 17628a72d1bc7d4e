// Inside libbvhfit_assimp.so only (src/module.h): the half of .dae/.fbx output that needs
// Assimp, behind tools/app/output_assimp.h's WriteAssimpMotion.
#pragma once

#include <string>

#include "cfg/apply.h"
#include "src/rig.h"
#include "src/status.h"

namespace bvhfit::app {

// The scene of `rig` read again (src/assimp/rig_assimp_import.h) with one animation named
// `animation_name` made from `motion`, exported by Assimp's exporter `exporter_name`
// ("collada", "fbx") into *bytes as Assimp writes it. The caller has checked rig and motion
// (WriteAssimpMotion); errors name `out_path`.
Status ExportAssimpMotion(const std::string& out_path, const char* exporter_name, const Rig& rig,
                          const TargetMotion& motion, const std::string& animation_name, std::string* bytes);

}  // namespace bvhfit::app
