#include "tools/app/app_feet.h"

#include <cctype>
#include <cmath>

#include <fmt/format.h>

#include "cfg/root_motion.h"
#include "heuristics/mapping.h"
#include "src/rig_measure.h"
#include "tools/app/app.h"

namespace bvhfit::app {
namespace {

std::string IntervalsText(const std::vector<ContactInterval>& intervals, double frame_time_s) {
  if (intervals.empty()) return "none";
  std::string s;
  for (const ContactInterval& c : intervals) {
    s += fmt::format("{}{}-{} ({:.3f}-{:.3f} s)", s.empty() ? "" : ", ", c.first, c.last,
                     static_cast<double>(c.first) * frame_time_s, static_cast<double>(c.last + 1) * frame_time_s);
  }
  return s;
}

bool IsBvhOutput(const std::string& path) {
  std::string ext = path.size() >= 4 ? path.substr(path.size() - 4) : "";
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".bvh";
}

}  // namespace

SourceLegs FindSourceLegs(const RawBvh& source) {
  SourceLegs out;
  const Skeleton skeleton = BvhSkeleton(source);
  const SkeletonRoles roles = AnalyseSkeleton(skeleton);
  // The same rule the measure applies to mapped pairs: each joint paired with itself.
  std::vector<int> joints;
  for (int j = 0; j < skeleton.size(); ++j) joints.push_back(j);
  std::vector<LegChain> same;
  FeetOfPairs(skeleton, joints, joints, roles.role, &out.feet, &out.chains, &same);
  out.leg_length = EstimateLegLength(skeleton, Vec3::UnitY());  // Y-up after --source-up
  return out;
}

Status FindSourceContacts(const RawBvh& source, const SourceLegs& legs, SourceContacts* out,
                          const BvhLocalFrames* frames) {
  if (legs.feet.empty()) {
    return Status::Error("foot contacts: the source has no joint in the role of a foot (LeftFoot/RightFoot); "
                         "expected a humanoid BVH");
  }
  return DetectSourceContacts(source, legs.feet, legs.leg_length, ContactThresholds{}, out, frames);
}

SourceFeet FindSourceFeet(const RawBvh& source, const BvhLocalFrames* frames) {
  SourceFeet out;
  out.legs = FindSourceLegs(source);
  out.contacts_status = FindSourceContacts(source, out.legs, &out.contacts, frames);
  return out;
}

std::string FormatContacts(const SourceContacts& c) {
  const ContactThresholds& t = c.thresholds;
  std::string s = fmt::format(
      "contacts: floor y = {:.6g}, leg length {:.6g} (source units); planted while height < {:g} leg and speed < "
      "{:g} leg/s, released above {:g}x, at least {:g} s\n",
      c.floor_height, c.leg_length, t.height_leg_lengths, t.speed_leg_lengths_per_s, t.release_factor,
      t.min_duration_s);
  for (const FootContacts& f : c.feet) {
    s += fmt::format("  {} ankle: {} contacts: {}\n", f.name, f.ankle.size(), IntervalsText(f.ankle, c.frame_time_s));
    if (f.foot.toe.joint >= 0) {
      s += fmt::format("  {} toe: {} contacts: {}\n", f.name, f.toe.size(), IntervalsText(f.toe, c.frame_time_s));
    } else {
      s += fmt::format("  {} toe: not measured (the foot has no toe joint or End Site)\n", f.name);
    }
  }
  return s;
}

TargetFeetFrame TargetFeetFrameOf(const Rig& rig, const SourceContacts& contacts, const ApplyOptions& apply) {
  return TargetFeetFrameFor(rig, contacts.floor_height, apply);
}

namespace {

// The stride mode an option text asks for; "" is the default (feet, scaled with --classic).
Status StrideFromOption(const std::string& stride, bool classic, StrideMode* mode) {
  if (!ParseStrideMode(stride.empty() ? (classic ? "scaled" : "feet") : stride, mode)) {
    return Status::Error(fmt::format("--stride {}: expected feet or scaled", stride));
  }
  if (classic && *mode == StrideMode::kFeet) {
    return Status::Error("--stride feet with --classic: Torque moves the root as the BVH does; expected --stride "
                         "scaled (the default with --classic)");
  }
  return Status::Ok();
}

// The source's legs, contacts and the target's legs and frame, once for stride and plant.
Status FindFeet(const RawBvh& source, const Rig& rig, const Cfg& cfg, const ApplyOptions& apply,
                const SourceFeet* source_feet, FeetSetup* out) {
  if (source_feet) {
    out->legs = source_feet->legs;
    out->contacts = source_feet->contacts;
    if (!source_feet->contacts_status) return source_feet->contacts_status;
  } else {
    out->legs = FindSourceLegs(source);
    if (Status s = FindSourceContacts(source, out->legs, &out->contacts); !s) return s;
  }
  for (const LegChain& chain : out->legs.chains) out->target_legs.push_back(TargetChainOf(chain, cfg));
  out->frame = TargetFeetFrameOf(rig, out->contacts, apply);
  return Status::Ok();
}

// --stride feet: the root path (cfg/root_path.h) on the output as it is before the hooks.
// `note` says what was done, or why the scaled root is kept.
Status StrideFromFeet(bool explicit_feet, bool feet_found, const std::string& why_no_feet, bool plant,
                      const RawBvh& source, const Rig& rig, const Cfg& cfg, const ApplyOptions& apply, FeetSetup* out,
                      std::string* note, const TargetMotion* uncorrected) {
  if (!feet_found) {
    if (explicit_feet) return Status::Error(fmt::format("--stride feet: {}", why_no_feet));
    *note = fmt::format("scaled (no foot contacts to keep still: {})", why_no_feet);
    return Status::Ok();
  }
  auto path = std::make_shared<StridePath>();
  StrideOptions options;
  options.hold_still = plant;
  if (Status s = BuildStridePath(source, rig, cfg, apply, out->contacts, out->target_legs, out->frame.up, options,
                                 path.get(), uncorrected);
      !s) {
    return s;
  }
  if (path->legs == 0 || path->contacts == 0) {
    const std::string why = path->legs == 0 ? fmt::format("no foot of {} is driven by the cfg", rig.path)
                                            : std::string("the source never plants a foot");
    if (explicit_feet) return Status::Error("--stride feet: " + why);
    *note = fmt::format("scaled ({})", why);
    return Status::Ok();
  }
  *note = fmt::format("feet (the root's horizontal path moves each planted foot as the source's{}: {} legs, {} "
                      "contacts)", plant ? ", held still for the plant" : "", path->legs, path->contacts);
  out->stride = std::move(path);
  return Status::Ok();
}

// The --feet mode an option text asks for; "" is the default: follow, none with --classic.
Status FeetModeFromOption(const std::string& feet, bool classic, std::string* mode) {
  *mode = feet.empty() ? (classic ? "none" : "follow") : feet;
  if (*mode != "none" && *mode != "follow" && *mode != "plant") {
    return Status::Error(fmt::format("--feet {}: expected none, follow or plant", feet));
  }
  if (classic && *mode != "none") {
    return Status::Error(fmt::format("--feet {} with --classic: Torque's importer has no foot IK; expected --feet "
                                     "none (the default with --classic)", *mode));
  }
  return Status::Ok();
}

// --feet follow|plant: the leg IK's plan (cfg/foot_plant.h) on the output as the stride
// leaves it. `note` says what it does; the default follow without a leg to move says why
// and leaves out->plan unset, an explicit mode is an error then.
Status FootPlanFromFeet(const std::string& feet, bool explicit_feet, const RawBvh& source, const Rig& rig,
                        const Cfg& cfg, const ApplyOptions& apply, const std::shared_ptr<StridePath>& path,
                        FeetSetup* out, std::string* note, const TargetMotion* uncorrected) {
  // The plan moves the feet from where the output puts them, the stride included.
  ApplyOptions strided = apply;
  if (path) strided.after_frame = [path](std::int64_t frame, std::vector<Transform>* local) {
    ApplyStridePath(*path, frame, local);
  };
  FootPlantOptions options;
  options.goal = feet == "follow" ? PlantGoal::kFollow : PlantGoal::kHold;
  auto plan = std::make_shared<FootPlan>();
  if (Status s = BuildFootPlan(source, rig, cfg, strided, out->contacts, out->target_legs, out->frame.up,
                               out->frame.floor_height, options, plan.get(), uncorrected);
      !s) {
    return s;
  }
  int contacts = 0;
  for (const PlantedLeg& leg : plan->legs) contacts += static_cast<int>(leg.contacts.size());
  if (plan->legs.empty() || (feet == "follow" && contacts == 0)) {
    const std::string why = plan->legs.empty()
                                ? fmt::format("no leg of {} is driven by the cfg as thigh, shin and foot; expected a "
                                              "humanoid mapping", rig.path)
                                : std::string("the source never plants a foot");
    if (explicit_feet || feet == "plant") return Status::Error(fmt::format("--feet {}: {}", feet, why));
    *note = fmt::format("none ({})", why);
    return Status::Ok();
  }
  *note = feet == "plant"
              ? fmt::format("plant ({} legs, {} contacts held by two-bone IK)", plan->legs.size(), contacts)
              : fmt::format("follow ({} legs, {} contacts: two-bone IK moves each planted foot as the source's)",
                            plan->legs.size(), contacts);
  out->plan = std::move(plan);
  return Status::Ok();
}

}  // namespace

Status FeetFromOptions(const std::string& feet_option, const std::string& root_motion, bool classic,
                       const std::string& out_path, const RawBvh& source, const Rig& rig, const Cfg& cfg,
                       ApplyOptions* apply, FeetSetup* out, const std::string& stride,
                       const SourceFeet* source_feet, const TargetMotion* uncorrected) {
  *out = FeetSetup{};
  std::string feet;
  if (Status s = FeetModeFromOption(feet_option, classic, &feet); !s) return s;
  const bool explicit_feet = !feet_option.empty();
  RootMotionMode mode;
  if (!ParseRootMotionMode(root_motion, &mode)) {
    return Status::Error(fmt::format("--root-motion {}: expected keep, in-place or extract", root_motion));
  }
  StrideMode stride_mode;
  if (Status s = StrideFromOption(stride, classic, &stride_mode); !s) return s;
  if (classic && mode != RootMotionMode::kKeep) {
    return Status::Error(fmt::format("--root-motion {} with --classic: Torque moves the root as the BVH does; "
                                     "expected --root-motion keep", root_motion));
  }
  RootMotion root;
  if (Status s = PlanRootMotion(mode, source, rig, cfg, *apply, IsBvhOutput(out_path), &root); !s) return s;
  bool feet_found = false;
  std::string why_no_feet;
  if (feet != "none" || stride_mode == StrideMode::kFeet) {
    const Status s = FindFeet(source, rig, cfg, *apply, source_feet, out);
    feet_found = s.ok();
    why_no_feet = s.ok() ? "" : s.message();
    if (!s && feet != "none") {
      if (explicit_feet) return Status::Error(fmt::format("--feet {}: {}", feet, s.message()));
      feet = "none";  // the default follows contacts only where there are some
    }
  }
  std::string stride_note = "scaled (the root as the scaled source moves it)";
  if (stride_mode == StrideMode::kFeet) {
    if (Status s = StrideFromFeet(!stride.empty(), feet_found, why_no_feet, feet == "plant", source, rig, cfg, *apply,
                                  out, &stride_note, uncorrected);
        !s) {
      return s;
    }
  }
  std::string feet_note = feet_found || feet_option == "none" || classic
                              ? feet
                              : fmt::format("none (no foot contacts to follow: {})", why_no_feet);
  const std::shared_ptr<StridePath> path = out->stride;
  if (feet != "none") {
    if (Status s = FootPlanFromFeet(feet, explicit_feet, source, rig, cfg, *apply, path, out, &feet_note, uncorrected);
        !s) {
      return s;
    }
  }
  out->note = fmt::format("feet: {}; stride: {}; root motion: {}", feet_note, stride_note, root.note);
  if (!out->plan && !path && mode == RootMotionMode::kKeep) return Status::Ok();
  const std::shared_ptr<FootPlan> plan = out->plan;
  const std::shared_ptr<RootMotion> root_plan = std::make_shared<RootMotion>(root);
  const Skeleton* skeleton = &rig.skeleton;
  apply->after_frame = [path, plan, root_plan, skeleton](std::int64_t frame, std::vector<Transform>* local) {
    if (path) ApplyStridePath(*path, frame, local);
    if (plan) ApplyFootPlan(*plan, *skeleton, frame, local);
    ApplyRootMotion(*root_plan, *skeleton, frame, local);
  };
  return Status::Ok();
}

}  // namespace bvhfit::app
