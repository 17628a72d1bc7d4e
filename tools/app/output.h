// Writing a retargeted motion (cfg/apply.h TargetMotion) in the format the output path's
// extension names. Every writer goes through a temporary file renamed into place, so a
// failed run leaves no output.
//
// .bvh: the target's skeleton as a BVH. BVH has no rest rotations, so the joint frames
//   are world-aligned at rest: OFFSET = rest world position minus the parent's, and each
//   joint's rotation channels hold G_parent^-1 * G_joint with G = world_rotation(frame) *
//   rest_world_rotation^-1; every joint's world position equals the motion's. The ROOT is
//   the skeleton's hips side (glTF rigs: FindPelvis, src/rig_measure.h; BVH rigs: their
//   own root): containers above it (Armature, Z_UP, RobotExpressive's floor-level Bone)
//   are not written, their transform is folded into the ROOT's world channels, so no
//   extra bone runs from the floor to the hips. Nodes outside the ROOT's subtree (IK
//   targets and poles under a container) become its children, and they and every other
//   node whose translation the motion changes (detached nodes, a carrier below the ROOT)
//   get position channels: Xposition Yposition Zposition Zrotation Xrotation Yrotation,
//   the position in the BVH parent's frame. Re-parenting them under the bone they follow
//   without position channels would only be right while they stay rigidly there; position
//   channels are right whatever the motion does, and three.js's BVHLoader, Blender's and
//   Assimp's importers all read position channels on any joint. Those joints and the
//   ROOT have OFFSET 0 0 0, because three.js adds the channels to the OFFSET while
//   Blender and Assimp replace it; so the zero pose is the rest pose relative to the
//   ROOT. Leaves get End Sites with the bone's real length (LeafBoneTail: the detached
//   node at the bone's end, else a neighbour's length along the bone axis; joints with
//   position channels a stub of half the median bone along their +Y), never 0 0 0.
//   Others rotate ZXY; the source frame time.
// .gltf/.glb: the TARGET FILE ITSELF (rig.path, loaded again with tinygltf) with every
//   mesh, skin, material, image and animation kept, plus one animation named
//   `animation_name`: per animated node one LINEAR sampler per path, one key per frame.
//   Skin joints are always animated (and any other node the motion moves): the rig's
//   rest may be the bind pose while the node TRS is another pose (Wizard.glb), so the
//   animation must set every joint's TRS for the skin to show the retargeted pose.
//   Each node's TRS is A_parent^-1 * A_node with A = world_rigid(frame) * K and
//   K = rest_world_rigid^-1 * rest_world_matrix (the rest scale/shear the rig dropped,
//   carried in the joint's own frame), so scaled armatures keep their scale. A scale
//   channel is written only when that TRS has a scale different from 1. Animated nodes
//   that used `matrix` get the equivalent TRS (glTF forbids animating a matrix node).
// .dsq: one Torque sequence named `animation_name` over the rig's nodes as Torque names
//   them when it loads the same target (src/torque_names.h), in Torque's node order:
//   every node's local rotation, and the translation of the root-translation carrier and
//   of every node whose translation differs from the file's node TRS (cfg/dsq.h has the
//   byte layout and the rules).
#pragma once

#include <cstdint>
#include <string>

#include "cfg/apply.h"
#include "src/rig.h"
#include "src/status.h"

namespace bvhfit::app {

struct OutputOptions {
  int bvh_decimals = 6;
  bool dsq_cyclic = false;  // .dsq: Torque's Cyclic flag (the last frame loops to the first)
  bool dsq_blend = false;   // .dsq: Torque's Blend flag (keyframes relative to frame 0)
  // false: .bvh and .glb outputs are renamed into place without an fsync; the caller
  // makes them durable (batch: one syncfs per group before report.json lists them).
  // .gltf and .dsq are always fsynced.
  bool sync = true;
  // .glb: the rig's JSON is serialised once per process (per rig and set of animated
  // `matrix` nodes) and each output adds only its animation's; false: tinygltf writes a
  // copy of the whole model every time. The bytes are the same (batch_glb_writer_test).
  bool reuse_rig_json = true;
};

// Dispatches on the extension of `out_path`: .bvh, .gltf, .glb, .dsq (any case). glTF output
// needs a glTF rig (it rewrites that file). Errors name the output; nothing is written.
Status WriteTargetMotion(const std::string& out_path, const Rig& rig, const TargetMotion& motion,
                         const std::string& animation_name, const OutputOptions& options = OutputOptions());

// Applies `cfg` to `source` (cfg/apply.h) and writes the result as WriteTargetMotion
// would. .bvh output is made and written frame by frame, so memory stays at the source
// plus one frame however long the clip. glTF output is made in two passes over the
// frames (which channels move, then their floats straight into the file's buffer), so
// memory is the source plus the output's buffer once (the .glb is written from it
// without a copy); a clip whose transforms fit in 64 MiB keeps them between the passes
// instead of applying the cfg twice. DSQ holds the whole motion (its writer needs every frame of a node
// together).
//
// Numbers: a value that does not fit the output's number type (glTF and DSQ store
// float32) is refused naming the node and frame; so are glTF key times that do not
// increase in float32 (a frame time too small for the clip's length).
Status WriteAppliedMotion(const std::string& out_path, const RawBvh& source, const Rig& rig, const Cfg& cfg,
                          const ApplyOptions& apply, const std::string& animation_name,
                          const OutputOptions& options = OutputOptions());

// Makes ahead of the write what .glb outputs onto `rig` reuse (OutputOptions::reuse_rig_json):
// the rig's JSON, when no node of its skeleton holds a `matrix` (then every output's animated
// nodes need none turned into TRS, so this is the JSON each one takes). For a caller with a
// core to spare while the motion is made (retarget); the outputs are the same bytes with or
// without it. Other rigs, and failures, leave it to the writer.
void PrepareGlbOutput(const Rig& rig);

// How many times this process serialised a rig's JSON for .glb outputs
// (OutputOptions::reuse_rig_json), for tests that outputs onto one rig share it.
std::int64_t GlbRigJsonsMade();

// The BVH that WriteTargetMotion writes, as data (for tests and other writers).
Status TargetMotionToBvh(const Rig& rig, const TargetMotion& motion, RawBvh* out);

// ZXY intrinsic Euler angles in degrees (R = Rz(z) * Rx(x) * Ry(y)), for BVH channels
// "Zrotation Xrotation Yrotation". Returns {z, x, y}.
Vec3 ZxyEulerDeg(const Mat3& r);

// ZxyEulerDeg(q.toRotationMatrix()) to the bit, for the BVH writer's hot loop: only the five
// matrix entries the angles read are formed (Eigen's own sums for them), and the gimbal test
// is |sin x| < 1 instead of cos(asin(sin x)) > 1e-12, the same test on doubles (below 1 the
// angle stays at least 1.5e-8 rad from 90 deg). `q` unit length.
Vec3 ZxyEulerDegOfUnitQuat(const Quat& q);

}  // namespace bvhfit::app
