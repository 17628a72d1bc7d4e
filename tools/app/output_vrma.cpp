#include "tools/app/output_vrma.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <limits>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <tiny_gltf.h>

#include "heuristics/mapping.h"
#include "src/gltf_model.h"
#include "src/quat_io.h"
#include "src/skeleton.h"

namespace bvhfit::app {

std::string VrmLabelOfRole(const std::string& role) {
  std::string label = role;
  if (!label.empty()) label[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(label[0])));
  return label;
}

namespace {

bool StartsWith(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }
bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// The side prefix of a role ("Left", "Right") or "".
std::string SideOf(const std::string& role) {
  if (StartsWith(role, "Left")) return "Left";
  if (StartsWith(role, "Right")) return "Right";
  return "";
}

const char* const kTorso[] = {"Spine", "Chest", "UpperChest", "Neck", "Head"};
const char* const kFingers[] = {"Index", "Middle", "Ring", "Little"};

bool IsTorso(const std::string& role) {
  return std::find(std::begin(kTorso), std::end(kTorso), role) != std::end(kTorso);
}
bool IsArm(const std::string& role, const std::string& side) {
  for (const char* part : {"Shoulder", "UpperArm", "LowerArm", "Hand"}) {
    if (role == side + part) return true;
  }
  return false;
}
bool IsFinger(const std::string& role, const std::string& side) {
  for (const char* finger : kFingers) {
    if (StartsWith(role, (side + finger).c_str())) return true;
  }
  return false;
}
bool IsLeg(const std::string& role, const std::string& side) {
  return role == side + "UpperLeg" || role == side + "LowerLeg";
}

// The VRM T-pose direction of an aimed role's segment (VRM 1.0: +Z forward, +X the
// character's left), or zero for roles that are not aimed (hips, feet, toes, thumbs, jaw).
Vec3 TPoseDirection(const std::string& role) {
  if (IsTorso(role)) return Vec3::UnitY();
  const std::string side = SideOf(role);
  if (side.empty()) return Vec3::Zero();
  if (IsArm(role, side) || IsFinger(role, side)) return side == "Left" ? Vec3(Vec3::UnitX()) : Vec3(-Vec3::UnitX());
  if (IsLeg(role, side)) return -Vec3::UnitY();
  return Vec3::Zero();
}

// The role whose joint an aimed role's segment ends at (the next bone of its chain),
// among the present ones; "" when the chain ends here.
std::string TailRole(const std::string& role, const std::vector<int>& joint_of_role) {
  auto present = [&](const std::string& r) {
    const int i = HumanoidRoleIndex(r);
    return i >= 0 && joint_of_role[i] >= 0;
  };
  if (IsTorso(role)) {
    const auto* it = std::find(std::begin(kTorso), std::end(kTorso), role);
    for (++it; it != std::end(kTorso); ++it) {
      if (present(*it)) return *it;
    }
    return "";
  }
  const std::string side = SideOf(role);
  const std::vector<std::pair<std::string, std::vector<std::string>>> next = {
      {"Shoulder", {"UpperArm"}},
      {"UpperArm", {"LowerArm"}},
      {"LowerArm", {"Hand"}},
      {"Hand", {"MiddleProximal", "IndexProximal", "RingProximal", "LittleProximal"}},
      {"UpperLeg", {"LowerLeg"}},
      {"LowerLeg", {"Foot"}},
  };
  for (const auto& [part, tails] : next) {
    if (role != side + part) continue;
    for (const std::string& t : tails) {
      if (present(side + t)) return side + t;
    }
    return "";
  }
  for (const char* finger : kFingers) {
    const std::string f = side + finger;
    if (role == f + "Proximal" && present(f + "Intermediate")) return f + "Intermediate";
    if (role == f + "Intermediate" && present(f + "Distal")) return f + "Distal";
  }
  return "";
}

// Where joint j's own bone ends at rest (world): its only child joint, else its only End
// Site; false when neither exists or there are several.
bool OwnTail(const Skeleton& skeleton, const std::vector<Vec3>& rest, int j, Vec3* tail) {
  const std::vector<int> children = skeleton.Children(j);
  if (children.size() == 1) {
    *tail = rest[children[0]];
    return true;
  }
  if (children.empty() && skeleton.end_sites[j].size() == 1) {
    *tail = rest[j] + skeleton.end_sites[j][0];
    return true;
  }
  return false;
}

// H: the turn of the source's rest hips frame onto VRM's (left +X, up +Y).
Status HipsFrame(const std::vector<Vec3>& rest, int hips, int left_leg, int right_leg, int head,
                 const std::string& path, Quat* world_tpose_from_rest) {
  const Vec3 left = rest[left_leg] - rest[right_leg];
  const Vec3 up = rest[head] - rest[hips];
  const Vec3 x = left.normalized();
  const Vec3 y = (up - up.dot(x) * x).normalized();
  if (left.norm() < 1e-9 * (1.0 + up.norm()) || !(y.norm() > 0.5) || !x.allFinite() || !y.allFinite()) {
    return Status::Error(fmt::format("{}: the rest pose has no hips frame (the hips are not between the legs, below "
                                     "the head); a VRM Animation needs one",
                                     path));
  }
  Mat3 frame;  // columns: the source's left, up and forward
  frame.col(0) = x;
  frame.col(1) = y;
  frame.col(2) = x.cross(y);
  *world_tpose_from_rest = Quat(Mat3(frame.transpose())).normalized();
  return Status::Ok();
}

// Fills bone.world_tpose_from_rest and how for bones in order (parents first).
void ChooseTPoseRotations(const Skeleton& skeleton, const std::vector<Vec3>& rest, const std::vector<int>& joint_of_role,
                          const std::vector<std::string>& role_of_bone, const Quat& hips_frame,
                          std::vector<VrmaBone>* bones) {
  for (size_t i = 0; i < bones->size(); ++i) {
    VrmaBone& b = (*bones)[i];
    const std::string& role = role_of_bone[i];
    const Quat inherited = b.parent < 0 ? hips_frame : (*bones)[b.parent].world_tpose_from_rest;
    b.world_tpose_from_rest = inherited;
    b.how = b.parent < 0 ? "hips frame (left hip - right hip, hips -> head) onto +X, +Y"
                         : "keeps its rest relation to " + (*bones)[b.parent].label;
    const Vec3 direction = TPoseDirection(role) + Vec3::Zero();  // + 0: no "-0" in the summary
    if (direction.isZero()) continue;
    Vec3 tail;
    std::string tail_name;
    int tail_joint = -1;
    const std::string tail_role = TailRole(role, joint_of_role);
    if (!tail_role.empty()) {
      tail_joint = joint_of_role[HumanoidRoleIndex(tail_role)];
      tail = rest[tail_joint];
      tail_name = VrmLabelOfRole(tail_role);
    } else if (OwnTail(skeleton, rest, b.source_joint, &tail)) {
      tail_name = "its own end";
    } else {
      continue;
    }
    const Vec3 segment = inherited * (tail - rest[b.source_joint]);
    if (segment.norm() < 1e-9 * (1.0 + rest[b.source_joint].norm())) continue;
    b.world_tpose_from_rest = (Quat::FromTwoVectors(segment, direction) * inherited).normalized();
    b.aimed = true;
    b.tail_joint = tail_joint;
    b.rest_segment = tail - rest[b.source_joint];
    b.how = fmt::format("aimed: segment to {} onto ({:g}, {:g}, {:g})", tail_name, direction.x(), direction.y(),
                        direction.z());
  }
}

// T-posed world positions (hips at the origin) of the bones, then of every source joint
// and End Site, to find the lowest point; fills rest_translation (source units for now).
double PlaceTPose(const Skeleton& skeleton, const std::vector<Vec3>& rest, std::vector<VrmaBone>* bones) {
  std::vector<Vec3> placed(bones->size(), Vec3::Zero());
  std::vector<int> bone_of_joint(skeleton.size(), -1);
  for (size_t i = 0; i < bones->size(); ++i) {
    VrmaBone& b = (*bones)[i];
    bone_of_joint[b.source_joint] = static_cast<int>(i);
    if (b.parent < 0) continue;
    const VrmaBone& p = (*bones)[b.parent];
    placed[i] = placed[b.parent] + p.world_tpose_from_rest * (rest[b.source_joint] - rest[p.source_joint]);
    b.rest_translation_m = placed[i] - placed[b.parent];
  }
  double lowest = 0.0;
  for (int j = 0; j < skeleton.size(); ++j) {
    int a = j;  // nearest bone at or above j; the hips for joints above it
    while (a != kNoParent && bone_of_joint[a] < 0) a = skeleton.parents[a];
    const int bone = a == kNoParent ? 0 : bone_of_joint[a];
    const VrmaBone& b = (*bones)[bone];
    const Vec3 p = placed[bone] + b.world_tpose_from_rest * (rest[j] - rest[b.source_joint]);
    lowest = std::min(lowest, p.y());
    for (const Vec3& end : skeleton.end_sites[j]) {
      lowest = std::min(lowest, (p + b.world_tpose_from_rest * end).y());
    }
  }
  return -lowest;
}

// The source's floor: the lowest joint or End Site (world Y) over at most ~2000 frames.
double SourceFloor(const RawBvh& source) {
  const Skeleton skeleton = BvhSkeleton(source);
  const std::int64_t step = std::max<std::int64_t>(1, source.num_frames / 2000);
  double floor = std::numeric_limits<double>::infinity();
  std::vector<Transform> world;
  for (std::int64_t f = 0; f < source.num_frames; f += step) {
    BvhFrameWorld(source, f, &world);
    for (int j = 0; j < skeleton.size(); ++j) {
      floor = std::min(floor, world[j].translation.y());
      for (const Vec3& end : skeleton.end_sites[j]) floor = std::min(floor, world[j].Apply(end).y());
    }
  }
  return std::isfinite(floor) ? floor : 0.0;
}

// Metres per source unit: the common length unit (m, dm, cm, mm, inch) that puts the hips
// nearest 0.95 m above the floor when that is a human hips height (0.6..1.3 m); else
// (CMU's BVH units are 0.0254/0.45 m, other files use their own) the scale that puts them
// at 0.95 m. VRM clients scale the hips translation by the ratio of hips heights
// (three-vrm-animation), so this only decides the size the file itself shows.
double GuessMetresPerUnit(double hips_height, std::string* note) {
  constexpr double kHipsMetres = 0.95;
  struct Unit {
    double metres;
    const char* name;
  };
  const Unit units[] = {{1.0, "metres"}, {0.1, "decimetres"}, {0.01, "centimetres"}, {0.001, "millimetres"},
                        {0.0254, "inches"}};
  auto off = [&](const Unit& u) { return std::abs(std::log(hips_height * u.metres / kHipsMetres)); };
  const Unit* best = &units[0];
  for (const Unit& u : units) {
    if (off(u) < off(*best)) best = &u;
  }
  const double hips_m = hips_height * best->metres;
  if (hips_m >= 0.6 && hips_m <= 1.3) {
    *note = fmt::format("source units taken as {}: hips {:.4g} units above the T-posed feet = {:.3g} m "
                        "(--metres-per-unit sets the scale)",
                        best->name, hips_height, hips_m);
    return best->metres;
  }
  *note = fmt::format("source units unknown (hips {:.4g} units above the T-posed feet: no length unit makes that "
                      "0.6..1.3 m); scaled to put the hips at {:g} m (--metres-per-unit sets the scale)",
                      hips_height, kHipsMetres);
  return kHipsMetres / hips_height;
}

}  // namespace

const std::vector<std::string>& RequiredVrmBones() {
  static const std::vector<std::string> kRequired = {
      "hips",         "spine",         "head",          "leftUpperArm", "leftLowerArm",  "leftHand",
      "rightUpperArm", "rightLowerArm", "rightHand",    "leftUpperLeg", "leftLowerLeg",  "leftFoot",
      "rightUpperLeg", "rightLowerLeg", "rightFoot"};
  return kRequired;
}

namespace {

// The source joint of each profile role that becomes a bone (-1: none), from the mapping
// heuristics' roles; errors name the VRM bones that VRM requires and were not found.
Status FindHumanoidJoints(const Skeleton& skeleton, const std::string& source_path, const VrmaOptions& options,
                          std::vector<int>* joint_of_role) {
  const SkeletonRoles roles = AnalyseSkeleton(skeleton);
  const std::vector<HumanoidRole>& profile = HumanoidProfile();
  joint_of_role->assign(profile.size(), -1);
  for (size_t r = 0; r < profile.size(); ++r) {
    const std::string& name = profile[r].name;
    // The eyes are lookAt's (the spec forbids them as bones); Root is not a VRM bone.
    if (name == "Root" || EndsWith(name, "Eye")) continue;
    (*joint_of_role)[r] = roles.Find(name);
  }
  const std::vector<std::string>& required = RequiredVrmBones();
  std::vector<std::string> missing;
  for (const std::string& label : required) {
    std::string role = label;
    role[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(role[0])));
    if ((*joint_of_role)[HumanoidRoleIndex(role)] < 0) missing.push_back(label);
  }
  if (!missing.empty()) {
    return Status::Error(fmt::format("{}: no joint was recognised as the VRM humanoid bone(s) {} that a VRM Animation "
                                     "needs",
                                     source_path, fmt::join(missing, ", ")));
  }
  if (options.only_roles.empty()) return Status::Ok();
  for (size_t r = 0; r < profile.size(); ++r) {
    const std::vector<std::string>& only = options.only_roles;
    const bool wanted = std::find(only.begin(), only.end(), profile[r].name) != only.end();
    const bool needed = std::find(required.begin(), required.end(), VrmLabelOfRole(profile[r].name)) != required.end();
    if (!wanted && !needed) (*joint_of_role)[r] = -1;
  }
  return Status::Ok();
}

// The bones in profile order (parents first), each under its nearest present VRM parent;
// `role_of_bone` gets each bone's profile role.
std::vector<VrmaBone> NestBones(const std::vector<int>& joint_of_role, std::vector<std::string>* role_of_bone) {
  const std::vector<HumanoidRole>& profile = HumanoidProfile();
  std::vector<VrmaBone> bones;
  std::vector<int> bone_of_role(profile.size(), -1);
  for (size_t r = 0; r < profile.size(); ++r) {
    if (joint_of_role[r] < 0) continue;
    VrmaBone b;
    b.label = VrmLabelOfRole(profile[r].name);
    b.source_joint = joint_of_role[r];
    for (std::string p = profile[r].parent; !p.empty(); p = profile[HumanoidRoleIndex(p)].parent) {
      if (bone_of_role[HumanoidRoleIndex(p)] >= 0) {
        b.parent = bone_of_role[HumanoidRoleIndex(p)];
        break;
      }
    }
    bone_of_role[r] = static_cast<int>(bones.size());
    bones.push_back(b);
    role_of_bone->push_back(profile[r].name);
  }
  return bones;
}

}  // namespace

Status BuildVrmaRig(const RawBvh& source, const std::string& source_path, const VrmaOptions& options,
                    VrmaRig* out) {
  if (source.num_frames < 1) return Status::Error(fmt::format("{}: the motion has no frames; nothing to write", source_path));
  const Skeleton skeleton = BvhSkeleton(source);
  std::vector<int> joint_of_role;
  if (Status s = FindHumanoidJoints(skeleton, source_path, options, &joint_of_role); !s) return s;
  VrmaRig rig;
  std::vector<std::string> role_of_bone;
  rig.bones = NestBones(joint_of_role, &role_of_bone);
  const std::vector<Vec3> rest = RestWorldPositions(skeleton);
  auto joint = [&](const char* role) { return joint_of_role[HumanoidRoleIndex(role)]; };
  Quat hips_frame;
  if (Status s = HipsFrame(rest, joint("Hips"), joint("LeftUpperLeg"), joint("RightUpperLeg"), joint("Head"),
                           source_path, &hips_frame);
      !s) {
    return s;
  }
  ChooseTPoseRotations(skeleton, rest, joint_of_role, role_of_bone, hips_frame, &rig.bones);
  rig.hips_rest_height = PlaceTPose(skeleton, rest, &rig.bones);
  if (!(rig.hips_rest_height > 0)) {
    return Status::Error(fmt::format("{}: in the T-pose nothing is below the hips; expected legs", source_path));
  }
  if (options.metres_per_unit > 0) {
    rig.metres_per_unit = options.metres_per_unit;
    rig.scale_note = fmt::format("{:g} metres per source unit (--metres-per-unit)", options.metres_per_unit);
  } else {
    rig.metres_per_unit = GuessMetresPerUnit(rig.hips_rest_height, &rig.scale_note);
  }
  rig.floor_height = SourceFloor(source);
  rig.bones[0].rest_translation_m = Vec3(0, rig.hips_rest_height, 0);
  for (VrmaBone& b : rig.bones) b.rest_translation_m *= rig.metres_per_unit;
  *out = std::move(rig);
  return Status::Ok();
}

void VrmaFrame(const RawBvh& source, const VrmaRig& rig, std::int64_t frame, std::vector<Transform>* world,
               std::vector<Quat>* key_rotation, Vec3* hips_translation_m) {
  BvhFrameWorld(source, frame, world);
  const size_t n = rig.bones.size();
  std::vector<Quat> from_tpose(n);  // N_b
  key_rotation->resize(n);
  for (size_t i = 0; i < n; ++i) {
    const VrmaBone& b = rig.bones[i];
    const Quat& w = (*world)[b.source_joint].rotation;
    Quat swing = Quat::Identity();
    if (b.tail_joint >= 0) {
      const Vec3 now = (*world)[b.tail_joint].translation - (*world)[b.source_joint].translation;
      const Vec3 rigid = w * b.rest_segment;
      if (now.norm() > 1e-9 * (1.0 + rigid.norm()) && rigid.norm() > 0) swing = Quat::FromTwoVectors(rigid, now);
    }
    from_tpose[i] = (swing * w * b.world_tpose_from_rest.conjugate()).normalized();
    (*key_rotation)[i] = b.parent < 0 ? from_tpose[i] : (from_tpose[b.parent].conjugate() * from_tpose[i]).normalized();
  }
  const Vec3 hips = (*world)[rig.bones[0].source_joint].translation;
  *hips_translation_m = rig.metres_per_unit * (hips - Vec3(0, rig.floor_height, 0));
}

namespace {

bool FitsFloat(double v) { return std::isfinite(v) && std::abs(v) <= std::numeric_limits<float>::max(); }

// Appends floats to buffer 0 as one buffer view + accessor; returns the accessor index.
int AddAccessor(tinygltf::Model* model, const std::vector<float>& values, int type, int components,
                bool with_min_max) {
  std::vector<unsigned char>& data = model->buffers[0].data;
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = data.size();
  view.byteLength = values.size() * sizeof(float);
  data.resize(data.size() + view.byteLength);
  std::memcpy(data.data() + view.byteOffset, values.data(), view.byteLength);
  model->bufferViews.push_back(view);
  tinygltf::Accessor accessor;
  accessor.bufferView = static_cast<int>(model->bufferViews.size()) - 1;
  accessor.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  accessor.count = values.size() / components;
  accessor.type = type;
  if (with_min_max) {  // glTF requires them on animation inputs
    const auto [lo, hi] = std::minmax_element(values.begin(), values.end());
    accessor.minValues = {*lo};
    accessor.maxValues = {*hi};
  }
  model->accessors.push_back(accessor);
  return static_cast<int>(model->accessors.size()) - 1;
}

void AddChannel(tinygltf::Model* model, int input, int output, int node, const char* path) {
  tinygltf::Animation& animation = model->animations[0];
  tinygltf::AnimationSampler sampler;
  sampler.input = input;
  sampler.output = output;
  sampler.interpolation = "LINEAR";
  animation.samplers.push_back(sampler);
  tinygltf::AnimationChannel channel;
  channel.sampler = static_cast<int>(animation.samplers.size()) - 1;
  channel.target_node = node;
  channel.target_path = path;
  animation.channels.push_back(channel);
}

// Nodes (one per bone, named after its source joint), the scene and the extension.
void AddHumanoid(const RawBvh& source, const VrmaRig& rig, tinygltf::Model* model) {
  tinygltf::Value::Object bones;
  for (size_t i = 0; i < rig.bones.size(); ++i) {
    const VrmaBone& b = rig.bones[i];
    tinygltf::Node node;
    node.name = source.joints[b.source_joint].name;
    node.translation = {b.rest_translation_m.x(), b.rest_translation_m.y(), b.rest_translation_m.z()};
    model->nodes.push_back(node);
    if (b.parent >= 0) model->nodes[b.parent].children.push_back(static_cast<int>(i));
    bones[b.label] = tinygltf::Value(tinygltf::Value::Object{{"node", tinygltf::Value(static_cast<int>(i))}});
  }
  tinygltf::Scene scene;
  scene.nodes = {0};
  model->scenes.push_back(scene);
  model->defaultScene = 0;
  tinygltf::Value::Object humanoid{{"humanBones", tinygltf::Value(bones)}};
  tinygltf::Value::Object extension{{"specVersion", tinygltf::Value(std::string("1.0"))},
                                    {"humanoid", tinygltf::Value(humanoid)}};
  model->extensionsUsed.push_back("VRMC_vrm_animation");
  model->extensions["VRMC_vrm_animation"] = tinygltf::Value(extension);
}

}  // namespace

Status WriteVrma(const std::string& out_path, const RawBvh& source, const VrmaRig& rig,
                 const std::string& animation_name) {
  if (source.num_frames < 1) return Status::Error(fmt::format("{}: the motion has no frames; nothing to write", out_path));
  const std::int64_t frames = source.num_frames;
  const size_t n = rig.bones.size();
  std::vector<float> times(frames);
  std::vector<std::vector<float>> rotations(n, std::vector<float>(static_cast<size_t>(frames) * 4));
  std::vector<float> hips(static_cast<size_t>(frames) * 3);
  std::vector<Transform> world;
  std::vector<Quat> keys, previous;
  Vec3 hips_m;
  for (std::int64_t f = 0; f < frames; ++f) {
    times[f] = static_cast<float>(static_cast<double>(f) * source.frame_time_s);
    if (f > 0 && !(times[f] > times[f - 1])) {
      return Status::Error(fmt::format("{}: key time of frame {} does not increase in float32 (frame time {} s); "
                                       "write a shorter clip",
                                       out_path, f, source.frame_time_s));
    }
    VrmaFrame(source, rig, f, &world, &keys, &hips_m);
    for (size_t i = 0; i < n; ++i) {
      // Neighbouring keys on the same hemisphere, so any interpolation takes the short way.
      if (f > 0 && keys[i].dot(previous[i]) < 0) keys[i].coeffs() = -keys[i].coeffs();
      const std::array<double, 4> xyzw = QuatToXyzw(keys[i]);
      for (int c = 0; c < 4; ++c) {
        if (!FitsFloat(xyzw[c])) {
          return Status::Error(fmt::format("{}: bone {} frame {}: rotation is not a finite float32", out_path,
                                           rig.bones[i].label, f));
        }
        rotations[i][static_cast<size_t>(f) * 4 + c] = static_cast<float>(xyzw[c]);
      }
    }
    previous = keys;
    for (int c = 0; c < 3; ++c) {
      if (!FitsFloat(hips_m[c])) {
        return Status::Error(fmt::format("{}: hips translation at frame {} does not fit float32", out_path, f));
      }
      hips[static_cast<size_t>(f) * 3 + c] = static_cast<float>(hips_m[c]);
    }
  }
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "bvhfit";
  model.buffers.emplace_back();
  AddHumanoid(source, rig, &model);
  model.animations.emplace_back();
  model.animations[0].name = animation_name;
  const int input = AddAccessor(&model, times, TINYGLTF_TYPE_SCALAR, 1, true);
  for (size_t i = 0; i < n; ++i) {
    AddChannel(&model, input, AddAccessor(&model, rotations[i], TINYGLTF_TYPE_VEC4, 4, false), static_cast<int>(i),
               "rotation");
  }
  AddChannel(&model, input, AddAccessor(&model, hips, TINYGLTF_TYPE_VEC3, 3, false), 0, "translation");
  // Written from the model's buffer without a copy (a long clip's keys are most of the file);
  // refuses a file over the GLB's 4 GiB before writing.
  return SaveGltfModelInPlace(&model, out_path);
}

std::string VrmaSummary(const RawBvh& source, const VrmaRig& rig) {
  std::string text;
  for (const VrmaBone& b : rig.bones) {
    text += fmt::format("  {:<24} {:<24} {}\n", b.label, source.joints[b.source_joint].name, b.how);
  }
  text += fmt::format("  {}\n", rig.scale_note);
  return text;
}

}  // namespace bvhfit::app
