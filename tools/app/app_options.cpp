// Option helpers shared by apply, solve, retarget and batch (declared in app.h).
#include <cmath>
#include <cstdlib>

#include <fmt/format.h>

#include "src/rig_measure.h"
#include "tools/app/app.h"

namespace bvhfit::app {

Status TargetAxesFromOption(const std::string& target_up, const Rig& rig, Mat3* c, std::string* note) {
  std::string why;
  if (target_up == "y") {
    *c = Mat3::Identity();
    why = "--target-up y: C = identity";
  } else if (target_up == "z") {
    *c = TorqueZUpFromYUp();
    why = "--target-up z: C = Torque's (x,y,z) -> (-x,z,y)";
  } else if (target_up == "auto") {
    std::string reason;
    *c = GuessTargetFromSourceAxes(rig, &reason);
    why = "--target-up auto: " + reason;
  } else {
    return Status::Error(fmt::format("--target-up {}: expected y, z or auto", target_up));
  }
  if (note) *note = why;
  return Status::Ok();
}

Status ScaleFromOption(const std::string& scale, const RawBvh& source, const Rig& rig, double* out, std::string* note) {
  if (scale == "auto") {
    const Skeleton source_skeleton = BvhSkeleton(source);
    const double source_leg = EstimateLegLength(source_skeleton, GuessUpAxis(source_skeleton));
    const double target_leg = EstimateLegLength(rig.skeleton, GuessUpAxis(rig.skeleton));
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

}  // namespace bvhfit::app
