// The target's skinned mesh for `render --mesh` is the library's (src/skinned_mesh.h): the
// same skinning the bone measure's lowest-vertex figure uses, so picture and number agree.
#pragma once

#include "src/skinned_mesh.h"

namespace bvhfit::render {

using bvhfit::LoadSkinnedMesh;
using bvhfit::SkinnedMesh;
using bvhfit::SkinVertices;

}  // namespace bvhfit::render
