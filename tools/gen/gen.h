// bvhfit-gen: makes the small data the project ships in datasets/ (and test fixtures).
// Each generator lives in its own tools/gen/gen_*.cpp.
#pragma once

#include <string>
#include <vector>

namespace bvhfit::gen {

using Args = std::vector<std::string>;

int GenWalk(const Args& args);  // procedural walk on a CMU-style 31-joint skeleton (gen_walk.cpp)
int GenRig(const Args& args);   // A-pose glTF rig with non-aligned local axes      (gen_rig.cpp)
int GenVrm(const Args& args);   // VRM 1.0 T-pose avatar, non-aligned local axes    (gen_vrm.cpp)

}  // namespace bvhfit::gen
