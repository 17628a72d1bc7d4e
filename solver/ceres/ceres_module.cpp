// The entry point of libbvhfit_ceres.so (src/module.h), the only symbol it exports.
#include "solver/fit_ceres.h"

namespace {

constexpr bvhfit::CeresFitModule kCeresModule{{bvhfit::kModuleAbi, sizeof(bvhfit::CeresFitModule)},
                                              &bvhfit::RefineAlignmentsWithCeres};

}  // namespace

extern "C" __attribute__((visibility("default"))) const void* bvhfit_ceres_module() { return &kCeresModule; }
