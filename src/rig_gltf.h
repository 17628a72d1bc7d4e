// glTF 2.0 rigs (.gltf, .glb): see Rig in src/rig.h for the node order and rest rules.
#pragma once

#include <string>

#include "src/rig.h"

namespace bvhfit {

Status LoadGltfRig(const std::string& path, const RigLoadOptions& options, Rig* out);

// The nearest rotation to a 3x3 matrix (det +1: the polar factor, by Newton's iteration
// when the matrix is a rotation times a scale up to rounding, else by SVD);
// `scale_deviation` (optional, always by SVD) gets the largest |singular value - 1|, 0
// for a rigid matrix.
Mat3 NearestRotation(const Mat3& m, double* scale_deviation = nullptr);

}  // namespace bvhfit
