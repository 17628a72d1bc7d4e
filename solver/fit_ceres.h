// The Ceres half of FitAlignments (solver/solve.h), in the module libbvhfit_ceres.so
// (src/module.h): Ceres and what it links (glog, gflags, SuiteSparse's CHOLMOD, CXSparse,
// LAPACK/BLAS, gfortran, OpenMP: 17 shared libraries, half of a bare start-up's page
// faults) are mapped only by a command that solves.
#pragma once

#include <vector>

#include "solver/solve.h"
#include "src/module.h"

namespace bvhfit {

// What the closed form decided, for the Ceres problem (solver/fit.cpp explains each).
struct CeresFitInput {
  const std::vector<AlignmentNode>* nodes = nullptr;
  const FitOptions* options = nullptr;
  const std::vector<bool>* twist_free = nullptr;           // per node: a twist no direction sees
  const std::vector<Vec3>* limb = nullptr;                 // the axis of that twist
  const std::vector<bool>* has_twist_reference = nullptr;  // per node: twist fixed to a constant
  const std::vector<Quat>* twist_reference = nullptr;
};

// Refines out->world_alignment (the closed form, one per node) in one Ceres problem; sets
// solve_ms and iterations. Errors when the solver gives no usable solution.
Status RefineAlignmentsWithCeres(const CeresFitInput& in, AlignmentFit* out);

struct CeresFitModule {
  ModuleAbi abi;
  Status (*refine)(const CeresFitInput& in, AlignmentFit* out);
};
constexpr const char* kCeresModuleFile = "libbvhfit_ceres.so";
constexpr const char* kCeresFactory = "bvhfit_ceres_module";

}  // namespace bvhfit
