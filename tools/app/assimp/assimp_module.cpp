// The entry points of libbvhfit_assimp.so (src/module.h): one table per interface, each
// returned by an extern "C" factory, the only symbols the module exports.
#include "src/assimp/rig_assimp_import.h"
#include "src/rig_assimp.h"
#include "tools/app/assimp/output_assimp_export.h"
#include "tools/app/output_assimp.h"

namespace {

constexpr bvhfit::AssimpRigModule kRigModule{{bvhfit::kModuleAbi, sizeof(bvhfit::AssimpRigModule)},
                                             &bvhfit::ImportAssimpRig};
constexpr bvhfit::app::AssimpOutputModule kOutputModule{
    {bvhfit::kModuleAbi, sizeof(bvhfit::app::AssimpOutputModule)}, &bvhfit::app::ExportAssimpMotion};

}  // namespace

extern "C" __attribute__((visibility("default"))) const void* bvhfit_assimp_rig_module() { return &kRigModule; }
extern "C" __attribute__((visibility("default"))) const void* bvhfit_assimp_output_module() { return &kOutputModule; }
