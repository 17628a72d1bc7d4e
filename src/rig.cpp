#include "src/rig.h"

#include <fmt/format.h>

#include "src/gltf_model.h"
#include "src/rig_assimp.h"
#include "src/rig_dts.h"
#include "src/rig_gltf.h"

namespace bvhfit {

Rig RigFromBvh(const RawBvh& bvh, const std::string& path) {
  Rig rig;
  rig.path = path;
  rig.format = "bvh";
  rig.skeleton = BvhSkeleton(bvh);
  rig.rest = RestSource::kNode;
  return rig;
}

Status LoadRig(const std::string& path, const RigLoadOptions& options, Rig* out) {
  const std::string ext = LowerExtension(path);
  if (ext == ".bvh") {
    RawBvh bvh;
    if (Status s = ReadBvhFile(path, BvhReadOptions{}, &bvh); !s) return s;
    if (bvh.joints.empty()) return Status::Error(fmt::format("{}: the BVH has no joints", path));
    *out = RigFromBvh(bvh, path);
    return Status::Ok();
  }
  if (IsGltfPath(path)) return LoadGltfRig(path, options, out);
  if (ext == ".dts") return LoadDtsRig(path, out);  // Torque shapes: src/rig_dts.h
  if (IsAssimpRigPath(path)) return LoadAssimpRig(path, options, out);
  return Status::Error(fmt::format("{}: unknown rig format '{}'; expected .bvh, .gltf, .glb, .vrm, .dts, or through Assimp "
                                   ".fbx, .dae, .x, .md5mesh, .smd, .ms3d, .b3d, .iqm, .ogex, .ase, .pmx, .assbin", path,
                                   PrintableForMessage(ext)));
}

const char* RestSourceName(RestSource rest) { return rest == RestSource::kBind ? "bind" : "node"; }

bool ParseRestSource(const std::string& text, RestSource* out) {
  if (text == "bind") {
    *out = RestSource::kBind;
    return true;
  }
  if (text == "node") {
    *out = RestSource::kNode;
    return true;
  }
  return false;
}

}  // namespace bvhfit
