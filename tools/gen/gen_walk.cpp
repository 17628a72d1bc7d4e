// bvhfit-gen walk [-o datasets/walk_cmu31.bvh] [--fps 30] [--seconds 2]: a procedural walk
// on a CMU-style 31-joint skeleton (the joint names and topology of CMU MotionBuilder-style
// 01_01: Hips, LHipJoint, LeftUpLeg, ..., zero-length helper joints, 7 End Sites). The
// proportions are this generator's own round numbers, in CMU-like units (hip height ~16.7).
// Zero pose is a T-pose facing +Z, left = +X, Y up; the motion lowers the arms and walks
// forward along +Z with a 1 s gait cycle.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "src/bvh.h"
#include "src/io.h"
#include "tools/gen/gen.h"

namespace bvhfit::gen {
namespace {

using C = BvhChannel;

struct Builder {
  RawBvh bvh;
  int Add(const std::string& name, int parent, const Vec3& offset, bool root = false) {
    BvhJoint joint;
    joint.name = name;
    joint.parent = parent;
    joint.offset = offset;
    joint.first_column = bvh.num_columns;
    if (root) joint.channels = {C::kXposition, C::kYposition, C::kZposition};
    for (C c : {C::kZrotation, C::kYrotation, C::kXrotation}) joint.channels.push_back(c);
    bvh.num_columns += static_cast<int>(joint.channels.size());
    bvh.joints.push_back(joint);
    return bvh.num_joints() - 1;
  }
  void EndSite(int joint, const Vec3& offset) { bvh.joints[joint].end_sites.push_back(offset); }
};

// side = +1 for left (+X), -1 for right.
void AddLeg(Builder* b, int hips, int side, const char* prefix, const char* hip_joint) {
  const std::string s = prefix;
  const int hip = b->Add(hip_joint, hips, Vec3::Zero());
  const int up = b->Add(s + "UpLeg", hip, Vec3(side * 1.6, -1.8, 0.6));
  const int leg = b->Add(s + "Leg", up, Vec3(0, -7.2, 0));
  const int foot = b->Add(s + "Foot", leg, Vec3(0, -7.2, 0));
  const int toe = b->Add(s + "ToeBase", foot, Vec3(0, -0.5, 2.2));
  b->EndSite(toe, Vec3(0, 0, 1.1));
}

void AddArm(Builder* b, int spine1, int side, const char* prefix, const char* fingers, const char* thumb) {
  const std::string s = prefix;
  const int shoulder = b->Add(s + "Shoulder", spine1, Vec3::Zero());
  const int arm = b->Add(s + "Arm", shoulder, Vec3(side * 3.3, 1.2, -0.3));
  const int fore = b->Add(s + "ForeArm", arm, Vec3(side * 5.0, 0, 0));
  const int hand = b->Add(s + "Hand", fore, Vec3(side * 3.4, 0, 0));
  const int base = b->Add(s + "FingerBase", hand, Vec3::Zero());
  const int f = b->Add(fingers, base, Vec3(side * 0.7, 0, 0));
  b->EndSite(f, Vec3(side * 0.6, 0, 0));
  const int t = b->Add(thumb, hand, Vec3::Zero());
  b->EndSite(t, Vec3(side * 0.55, 0, 0.55));
}

RawBvh BuildSkeleton() {
  Builder b;
  const int hips = b.Add("Hips", kNoParent, Vec3::Zero(), /*root=*/true);
  AddLeg(&b, hips, +1, "Left", "LHipJoint");
  AddLeg(&b, hips, -1, "Right", "RHipJoint");
  const int lower_back = b.Add("LowerBack", hips, Vec3::Zero());
  const int spine = b.Add("Spine", lower_back, Vec3(0, 2.0, -0.1));
  const int spine1 = b.Add("Spine1", spine, Vec3(0, 2.0, 0));
  const int neck = b.Add("Neck", spine1, Vec3::Zero());
  const int neck1 = b.Add("Neck1", neck, Vec3(0, 1.7, 0.1));
  const int head = b.Add("Head", neck1, Vec3(0, 1.7, 0));
  b.EndSite(head, Vec3(0, 1.8, 0));
  AddArm(&b, spine1, +1, "Left", "LFingers", "LThumb");
  AddArm(&b, spine1, -1, "Right", "RFingers", "RThumb");
  return b.bvh;
}

// Sets the joint's Z, Y, X rotation (degrees) in `row`.
void SetRotation(const RawBvh& bvh, const std::string& name, double z, double y, double x, double* row) {
  for (const BvhJoint& joint : bvh.joints) {
    if (joint.name != name) continue;
    const int rot = joint.first_column + (joint.parent == kNoParent ? 3 : 0);
    row[rot] = z;
    row[rot + 1] = y;
    row[rot + 2] = x;
    return;
  }
  std::fprintf(stderr, "bvhfit-gen walk: no joint %s\n", name.c_str());
  std::abort();
}

// Frame `f` of the walk at `fps`: the root's path and every joint's rotation in its row.
void PoseWalkFrame(RawBvh* bvh, std::int64_t f, double fps) {
  const double hip_height = 1.8 + 7.2 + 7.2 + 0.5;  // legs straight down in the zero pose
  const double speed = 20.0;                         // units per second (~1.2 m/s at ~6 cm per unit)
  const double cycle_s = 1.0;                        // two steps
  const double t = static_cast<double>(f) / fps;
  const double phase = 2 * kPi * t / cycle_s;  // left leg swings forward while sin(phase) rises
  const double s = std::sin(phase), c = std::cos(phase);
  double* row = bvh->Row(f);
  row[0] = 0.4 * s;                                        // side sway towards the stance leg
  row[1] = hip_height - 0.35 + 0.25 * std::cos(2 * phase);  // bob twice per cycle
  row[2] = speed * t;
  SetRotation(*bvh, "Hips", 2.0 * s, 5.0 * s, 3.0, row);  // tilt, twist, slight forward lean
  // Hip flexion: a negative X rotation swings the leg forward (+Z). Knees bend in swing.
  const double left_knee = 5 + 40 * std::pow(std::max(0.0, c), 2);
  const double right_knee = 5 + 40 * std::pow(std::max(0.0, -c), 2);
  SetRotation(*bvh, "LeftUpLeg", 0, 0, -25 * s - 3, row);
  SetRotation(*bvh, "RightUpLeg", 0, 0, 25 * s - 3, row);
  SetRotation(*bvh, "LeftLeg", 0, 0, left_knee, row);
  SetRotation(*bvh, "RightLeg", 0, 0, right_knee, row);
  SetRotation(*bvh, "LeftFoot", 0, 0, -8 * s - 0.4 * left_knee, row);
  SetRotation(*bvh, "RightFoot", 0, 0, 8 * s - 0.4 * right_knee, row);
  SetRotation(*bvh, "Spine", 0, -4 * s, -1, row);  // counter-twist against the pelvis
  SetRotation(*bvh, "Neck1", 0, -1 * s, 2, row);
  // Arms down from the T (Z by -+75 deg), swinging against the legs about the arm's Y.
  SetRotation(*bvh, "LeftArm", -75, 20 * s, 0, row);
  SetRotation(*bvh, "RightArm", 75, 20 * s, 0, row);
  SetRotation(*bvh, "LeftForeArm", 0, -15 - 8 * std::max(0.0, -s), 0, row);
  SetRotation(*bvh, "RightForeArm", 0, 15 + 8 * std::max(0.0, s), 0, row);
}

// The walk as a BVH file with 4 decimals, atomically; false after saying why.
bool WriteWalk(const RawBvh& bvh, const std::string& out) {
  AtomicFile file;
  if (Status st = file.Open(out); !st) {
    std::fprintf(stderr, "bvhfit-gen walk: %s\n", st.message().c_str());
    return false;
  }
  BvhWriteOptions options;
  options.decimals = 4;
  if (Status st = WriteBvh(bvh, options, file.stream()); !st) {
    std::fprintf(stderr, "bvhfit-gen walk: %s: %s\n", out.c_str(), st.message().c_str());
    return false;
  }
  if (Status st = file.Commit(); !st) {
    std::fprintf(stderr, "bvhfit-gen walk: %s\n", st.message().c_str());
    return false;
  }
  return true;
}

}  // namespace

int GenWalk(const Args& args) {
  std::string out = "datasets/walk_cmu31.bvh";
  double fps = 30.0, seconds = 2.0;
  for (size_t i = 0; i < args.size(); ++i) {
    if ((args[i] == "-o" || args[i] == "--output") && i + 1 < args.size()) {
      out = args[++i];
    } else if (args[i] == "--fps" && i + 1 < args.size()) {
      fps = std::atof(args[++i].c_str());
    } else if (args[i] == "--seconds" && i + 1 < args.size()) {
      seconds = std::atof(args[++i].c_str());
    } else {
      std::fprintf(stderr, "usage: bvhfit-gen walk [-o OUT.bvh] [--fps 30] [--seconds 2]\n");
      return 2;
    }
  }
  if (!(fps > 0 && fps <= 1000) || !(seconds > 0 && seconds <= 600)) {
    std::fprintf(stderr, "bvhfit-gen walk: expected 0 < fps <= 1000 and 0 < seconds <= 600\n");
    return 2;
  }
  RawBvh bvh = BuildSkeleton();
  bvh.frame_time_s = 1.0 / fps;
  bvh.num_frames = static_cast<std::int64_t>(std::llround(seconds * fps));
  bvh.declared_frames = bvh.num_frames;
  bvh.values.assign(static_cast<size_t>(bvh.num_frames * bvh.num_columns), 0.0);
  for (std::int64_t f = 0; f < bvh.num_frames; ++f) PoseWalkFrame(&bvh, f, fps);
  if (!WriteWalk(bvh, out)) return 2;
  std::printf("wrote %s: %d joints, %lld frames at %g fps\n", out.c_str(), bvh.num_joints(),
              static_cast<long long>(bvh.num_frames), fps);
  return 0;
}

}  // namespace bvhfit::gen
