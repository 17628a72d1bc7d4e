// Option helpers shared by apply, solve, retarget and batch (declared in app.h).
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>

#include <fmt/format.h>

#include "cfg/foot_ground.h"
#include "heuristics/mapping.h"
#include "solver/solve.h"
#include "src/rig_measure.h"
#include "src/skinned_mesh.h"
#include "tools/app/app.h"

namespace bvhfit::app {
namespace {

// The body as `map` sees it (the same roles), for the up axis and the leg length.
BodyParts RigBodyParts(const Skeleton& skeleton, const SkeletonHints& hints) {
  return BodyPartsOf(skeleton, AnalyseSkeleton(skeleton, hints));
}

}  // namespace

Status TargetAxesFromOption(const std::string& target_up, const Rig& rig, Mat3* c, std::string* note) {
  std::string why;
  if (target_up == "y") {
    *c = Mat3::Identity();
    why = "--target-up y: C = identity";
  } else if (target_up == "z") {
    *c = ZUpTargetFromSourceAxes(rig);
    why = rig.format == "bvh" ? "--target-up z: a Z-up BVH target: C = the inverse of --source-up z's turn, (x,y,z) -> (x,-z,y)"
                              : "--target-up z: C = Torque's (x,y,z) -> (-x,z,y)";
  } else if (target_up == "auto") {
    std::string reason;
    *c = GuessTargetFromSourceAxes(rig, RigBodyParts(rig.skeleton, HintsFromRig(rig)), &reason);
    why = "--target-up auto: " + reason;
  } else {
    return Status::Error(fmt::format("--target-up {}: expected y, z or auto", target_up));
  }
  if (note) *note = why;
  return Status::Ok();
}

Status CheckTorqueEngine(const std::string& torque) {
  if (torque == "tge" || torque == "t3d") return Status::Ok();
  return Status::Error(fmt::format("--torque {}: expected tge (TGE/TSE) or t3d (Torque3D)", PrintableForMessage(torque)));
}

Status ScaleFromOption(const std::string& scale, const RawBvh& source, const Rig& rig, double* out, std::string* note) {
  if (scale == "auto") {
    const Skeleton source_skeleton = BvhSkeleton(source);
    const BodyParts source_parts = RigBodyParts(source_skeleton, SkeletonHints{});
    const BodyParts target_parts = RigBodyParts(rig.skeleton, HintsFromRig(rig));
    const double source_leg =
        EstimateLegLength(source_skeleton, source_parts, GuessUpAxis(source_skeleton, source_parts));
    const double target_leg = EstimateLegLength(rig.skeleton, target_parts, GuessUpAxis(rig.skeleton, target_parts));
    if (!(source_leg > 0.0) || !(target_leg > 0.0)) {
      *out = 1.0;
      if (note) *note = "--scale auto: a leg length could not be measured; scale 1 (pass --scale S)";
      return Status::Ok();
    }
    *out = target_leg / source_leg;
    if (!std::isfinite(*out) || !(*out > 0.0)) {  // a leg of 1e-300 against one of 1e10
      return Status::Error(fmt::format("--scale auto: target leg {:g} ({}) / source leg {:g} is not a finite positive "
                                       "scale; expected legs in comparable units, or pass --scale S",
                                       target_leg, rig.path, source_leg));
    }
    if (note) {
      *note = fmt::format("--scale auto: target leg {:.6g} / source leg {:.6g} = {:.6g}", target_leg, source_leg, *out);
    }
    return Status::Ok();
  }
  char* end = nullptr;
  const double v = std::strtod(scale.c_str(), &end);
  if (scale.empty() || *end != '\0' || !std::isfinite(v) || v <= 0.0) {
    return Status::Error(fmt::format("--scale {}: expected a positive number or auto", scale));
  }
  *out = v;
  if (note) *note = fmt::format("--scale {:.6g}", v);
  return Status::Ok();
}

namespace {

// The root line's source bone height above the source's floor in its standing pose
// (ChooseReferenceFrame: the zero pose, else the first standing frame). The floor is the
// lowest joint or End Site of that bone's subtree: a dummy root at the origin (Bandai's
// joint_Root) is not a foot. `pose` names the pose used.
double SourceRootAboveFloor(const RawBvh& source, const Rig& rig, int source_root, std::string* pose,
                            double* floor_height, const FloorPlan* prepared) {
  const Skeleton skeleton = BvhSkeleton(source);
  Mapping mapping;
  std::int64_t frame = -1;
  std::string why;
  if (prepared) {
    if (prepared->mapped) frame = ChooseReferenceFrame(source, prepared->mapping, &why);
  } else if (MapSkeletons(skeleton, rig.skeleton, MapOptions{}, &mapping).ok()) {
    frame = ChooseReferenceFrame(source, mapping, &why);
  }
  std::vector<Transform> world;
  if (frame >= 0) {
    BvhFrameWorld(source, frame, &world);
  } else {
    world = RestWorld(skeleton);
  }
  *pose = frame >= 0 ? fmt::format("frame {}", frame) : std::string("zero pose");
  Skeleton body = skeleton;
  for (int j = 0; j < body.size(); ++j) {
    bool inside = false;
    for (int a = j; a != kNoParent && !inside; a = body.parents[a]) inside = a == source_root;
    if (!inside) {  // counts as the root bone itself, never lower
      world[j] = world[source_root];
      body.end_sites[j].clear();
    }
  }
  const Vec3 up = Vec3::UnitY();  // the source is Y-up after --source-up (src/conventions.h)
  *floor_height = LowestJointHeight(body, world, up);
  return world[source_root].translation.dot(up) - *floor_height;
}

// The height of the ground the source stands on in its clip: the median, over up to 200
// evenly spaced frames, of the lowest joint or End Site of the root line's bone subtree
// (the planted foot). Not the zero pose's: that one hangs wherever its root OFFSET is.
double SourceGroundHeight(const RawBvh& source, int source_root) {
  const Skeleton skeleton = BvhSkeleton(source);
  Skeleton body = skeleton;
  std::vector<bool> inside(body.size(), false);
  for (int j = 0; j < body.size(); ++j) {
    for (int a = j; a != kNoParent && !inside[j]; a = body.parents[a]) inside[j] = a == source_root;
    if (!inside[j]) body.end_sites[j].clear();
  }
  std::vector<double> lowest;
  std::vector<Transform> world;
  const std::int64_t step = std::max<std::int64_t>(1, source.num_frames / 200);
  for (std::int64_t f = 0; f < source.num_frames; f += step) {
    BvhFrameWorld(source, f, &world);
    for (int j = 0; j < body.size(); ++j) {
      if (!inside[j]) world[j] = world[source_root];  // counts as the root bone itself, never lower
    }
    lowest.push_back(LowestJointHeight(body, world, Vec3::UnitY()));
  }
  if (lowest.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::nth_element(lowest.begin(), lowest.begin() + static_cast<std::ptrdiff_t>(lowest.size() / 2), lowest.end());
  return lowest[lowest.size() / 2];
}

// The target nodes of the toes and feet roles (as `map` pairs the two skeletons) that a cfg
// line drives and that no driven node hangs below: leaves, and feet whose toes no source
// joint drives (they follow the foot rigidly, so turning the foot turns no driven segment;
// Biovision's toeless ankles onto CesiumMan and RiggedFigure put those toes 0.09 leg lengths
// under the floor). A foot whose toes are driven is aimed at the source's toes through them
// and is left alone; its toes are turned. Toes first: a toe bent into the floor is turned
// before its foot is. `leg_nodes` (optional): every target node a leg role (thigh, shin,
// foot, toes) maps, whose skin the body lift keeps above the floor (cfg/foot_ground.h).
std::vector<int> DrivenTargetFeet(const Mapping& mapping, const Rig& rig, const Cfg& cfg,
                                  std::vector<int>* leg_nodes = nullptr) {
  std::vector<int> feet;
  const Skeleton& s = rig.skeleton;
  std::vector<bool> driven(s.size(), false);
  for (const CfgLine& line : cfg.lines) {
    if (line.target >= 0 && line.target < s.size()) driven[line.target] = true;
  }
  std::vector<bool> driven_below(s.size(), false);
  for (int j = s.size() - 1; j >= 0; --j) {  // children come after their parents
    if (s.parents[j] != kNoParent && (driven[j] || driven_below[j])) driven_below[s.parents[j]] = true;
  }
  for (const char* role : {"LeftToes", "RightToes", "LeftFoot", "RightFoot"}) {
    for (const BonePair& pair : mapping.pairs) {
      if (pair.role != role || pair.target < 0 || pair.target >= s.size()) continue;
      if (driven[pair.target] && !driven_below[pair.target]) feet.push_back(pair.target);
    }
  }
  if (leg_nodes) {
    for (const BonePair& pair : mapping.pairs) {
      if (pair.target < 0 || pair.target >= s.size()) continue;
      for (const char* role : {"LeftUpperLeg", "LeftLowerLeg", "LeftFoot", "LeftToes", "RightUpperLeg",
                               "RightLowerLeg", "RightFoot", "RightToes"}) {
        if (pair.role == role) leg_nodes->push_back(pair.target);
      }
    }
  }
  return feet;
}

// How far below the rest floor a foot may go before it is turned toward flat, in target leg
// lengths: the rigs' own authored walks reach 0.03-0.07 (issue 13), so a foot that stays
// within 0.02 is left exactly as the source moves it.
constexpr double kFootGroundAllowanceLeg = 0.02;

// How far (in the source's own legs: its root's height above its floor) the ground a clip
// stands on may lie from its world's origin plane before that plane is taken for not its
// floor (`--floor source`): a standing figure's median lowest point is within a tenth of a
// leg of its floor, however it hops; a clip rooted at its hips is a whole leg off.
constexpr double kGroundOffOriginLeg = 0.5;

}  // namespace

RigFloor PrepareRigFloor(const Rig& rig, bool with_mesh) {
  RigFloor out;
  out.up = GuessUpAxis(rig.skeleton);
  out.rest_floor_height = RestFloorHeight(rig, out.up, &out.rest_floor_what);
  if (with_mesh && rig.format == "gltf" && rig.skin >= 0) {
    auto mesh = std::make_shared<SkinnedMesh>();
    if (LoadSkinnedMesh(rig, mesh.get()).ok()) {
      out.mesh_rest_floor = LowestSkinnedHeight(*mesh, RestWorld(rig.skeleton), out.up);
      out.mesh = std::move(mesh);
    }
  }
  return out;
}

FloorPlan PrepareFloorPlan(const RawBvh& source, const Rig& rig, const Cfg& cfg) {
  FloorPlan out;
  out.mapped = MapSkeletons(BvhSkeleton(source), rig.skeleton, MapOptions{}, &out.mapping).ok();
  if (out.mapped) out.driven_feet = DrivenTargetFeet(out.mapping, rig, cfg, &out.leg_nodes);
  return out;
}


namespace {

// The root line: the target node the root translation goes to and the source bone driving
// it; false when the cfg has none (nothing to correct).
bool FindRootLine(const RawBvh& source, const Rig& rig, const Cfg& cfg, const ApplyOptions& apply, int* target_root,
                  int* source_root) {
  *target_root = RootTranslationNode(source, cfg, apply);
  *source_root = -1;
  for (const CfgLine& line : cfg.lines) {
    if (line.target == *target_root) *source_root = line.source;
  }
  return *target_root >= 0 && *target_root < rig.skeleton.size() && *source_root >= 0 &&
         *source_root < source.num_joints();
}

// The rest-pose half of `--floor source`: each side's root height above its own floor.
struct RootHeights {
  double source = 0.0;  // h_s, source units (SourceRootAboveFloor)
  double target = 0.0;  // h_t, target units (RestFloorHeight)
  std::string source_pose, target_floor_what;
};
RootHeights MeasureRootHeights(const RawBvh& source, const Rig& rig, const RigFloor& rig_floor, int target_root,
                               int source_root, const FloorPlan* floor_plan) {
  RootHeights h;
  double source_floor = 0.0;
  h.source = SourceRootAboveFloor(source, rig, source_root, &h.source_pose, &source_floor, floor_plan);
  h.target = RestWorld(rig.skeleton)[target_root].translation.dot(rig_floor.up) - rig_floor.rest_floor_height;
  h.target_floor_what = rig_floor.rest_floor_what;
  return h;
}

// Where the output stands: apply->floor_height (the source's ground, scaled) and the root
// correction along the target's up. The root sits h_t above that ground when the source's
// root sits h_s above its own. Not always the rest floor: a rig whose bind pose floats above
// its node pose (raylib's girl: bind hips 1.24, node hips 0.62) has its rest floor up there.
// A clip whose ground lies far from its world's origin plane (its root channels put the
// hips at the origin and the feet a leg below it: MakeHuman's and MHX's Z-up rigs,
// Biovision's debug.bvh) does not stand on that plane, and scaling its ground would put the
// target a leg under its own floor (three.js: RobotExpressive's feet 0.95-0.99 leg lengths
// below the rest floor while the summary, judged against that scaled ground, said -0.02).
// Its ground is moved onto the target's floor plane instead (`*ground_off_origin`, `*ground`
// in source units). A clip on its origin plane (every mocap clip we have: the median lowest
// point within a tenth of a leg, hops included) keeps its exact heights.
double PlaceOnSourceGround(const RawBvh& source, int source_root, const RootHeights& h, const Vec3& target_up,
                           ApplyOptions* apply, bool* ground_off_origin, double* ground) {
  double correction = h.target - apply->scale * h.source;
  const double source_up_along_target = (apply->target_from_source_axes * Vec3::UnitY()).dot(target_up);
  *ground = SourceGroundHeight(source, source_root);
  apply->floor_height = apply->scale * *ground * source_up_along_target;
  *ground_off_origin = std::isfinite(*ground) && std::abs(*ground) > kGroundOffOriginLeg * h.source;
  if (*ground_off_origin) {
    correction -= apply->floor_height;
    apply->floor_height = 0.0;
  }
  apply->root_offset = correction * target_up;
  return correction;
}

// A rig with a skinned mesh gets its feet kept above the floor and its body lifted where
// its legs would still go below it (cfg/foot_ground.h); returns what was done. On the rest
// floor (KeptFloorHeight): the ground estimate is a median of the source's lowest points and
// can sit a few hundredths of a leg above where the lift put the feet (CMU 01_01 ->
// CesiumMan), where turning feet that stand on their rest floor would bend aimed toes away
// from the source's, or below it, where the legs would stand under the floor a viewer shows.
std::string GroundFeetOnFloor(const FloorPlan& plan, const Rig& rig, const RigFloor& rig_floor, int target_root,
                              double h_target, ApplyOptions* apply) {
  if (apply->classic) return "feet: not grounded (--classic)";
  if (rig.format != "gltf" || rig.skin < 0 || !rig_floor.mesh) return "feet: not grounded (no skinned mesh)";
  apply->feet = PrepareFootGround(rig.skeleton, rig_floor.mesh, rig_floor.up,
                                  KeptFloorHeight(apply->floor_height, rig_floor.mesh_rest_floor, h_target),
                                  kFootGroundAllowanceLeg * h_target, plan.driven_feet, plan.leg_nodes, target_root);
  if (!apply->feet) return "feet: not grounded (no foot or leg with skinned vertices)";
  return fmt::format("feet kept within {:.2f} leg lengths of the floor (turned toward flat about the ankle{})",
                     kFootGroundAllowanceLeg,
                     apply->feet->lifted.empty() ? "" : "; the body lifted in frames whose legs are still below it");
}

}  // namespace

Status FloorFromOption(const std::string& floor, const RawBvh& source, const Rig& rig, const Cfg& cfg,
                       ApplyOptions* apply, std::string* note, const RigFloor* rig_floor, const FloorPlan* floor_plan) {
  apply->root_offset = Vec3::Zero();
  apply->feet = nullptr;
  apply->floor_height = std::numeric_limits<double>::quiet_NaN();
  if (floor == "none") {
    if (note) *note = "--floor none: the plain scaled root";
    return Status::Ok();
  }
  if (floor != "source") return Status::Error(fmt::format("--floor {}: expected source or none", floor));
  int target_root = -1, source_root = -1;
  if (!FindRootLine(source, rig, cfg, *apply, &target_root, &source_root)) {
    if (note) *note = "--floor source: no root line, nothing to correct";
    return Status::Ok();
  }
  // Without a prepared one, the mesh only where the feet are grounded (not --classic).
  const RigFloor prepared = rig_floor ? RigFloor() : PrepareRigFloor(rig, !apply->classic);
  const RigFloor& rig_only = rig_floor ? *rig_floor : prepared;
  // One mapping for the standing pose and the grounded feet, unless the caller made it once.
  const FloorPlan own_plan = floor_plan ? FloorPlan() : PrepareFloorPlan(source, rig, cfg);
  const FloorPlan& plan = floor_plan ? *floor_plan : own_plan;
  const RootHeights h = MeasureRootHeights(source, rig, rig_only, target_root, source_root, &plan);
  if (!std::isfinite(h.source) || !std::isfinite(h.target)) {
    if (note) *note = "--floor source: a floor could not be measured; the plain scaled root";
    return Status::Ok();
  }
  bool ground_off_origin = false;
  double ground = 0.0;
  const double correction = PlaceOnSourceGround(source, source_root, h, rig_only.up, apply, &ground_off_origin, &ground);
  const std::string feet_note = GroundFeetOnFloor(plan, rig, rig_only, target_root, h.target, apply);
  if (note) {
    *note = fmt::format("--floor source: target '{}' {:.6g} above its floor ({}), source '{}' {:.6g} x scale {:.6g} = "
                        "{:.6g} above its floor ({}); root moved {:+.6g} along the target's up",
                        rig.skeleton.names[target_root], h.target, h.target_floor_what,
                        source.joints[source_root].name, h.source, apply->scale, apply->scale * h.source,
                        h.source_pose, correction);
    if (ground_off_origin) {
      *note += fmt::format(" (with the source's ground, {:.6g} from its origin plane: {:.2f} of its leg, onto the "
                           "target's floor)", ground, ground / h.source);
    }
    *note += "; " + feet_note;
  }
  return Status::Ok();
}

}  // namespace bvhfit::app
