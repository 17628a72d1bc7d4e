// The classic Torque retarget cfg (../shared/docs/cfg-format.md) and Torque's Euler
// convention. This header is the only place Torque's M(x,y,z) and toEuler live.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "src/conventions.h"
#include "src/status.h"

namespace bvhfit {

// An Euler triple as written in a cfg, DEGREES, Torque's meaning (see TorqueEulerMatrix).
struct EulerDeg {
  double x = 0.0, y = 0.0, z = 0.0;
};

// Torque's MatrixF(EulerF): M(x,y,z) = Ry(-y) * Rx(-x) * Rz(-z) (every angle negated).
Mat3 TorqueEulerMatrix(const EulerDeg& euler);
// Torque's MatrixF::toEuler(), the inverse of TorqueEulerMatrix for |x| < 90 degrees.
EulerDeg TorqueToEuler(const Mat3& m);

// One line `S;T;(a);(b);(c);(d);`.
struct CfgLine {
  int source = 0;            // BVH joint index (file order)
  int target = 0;            // target node index (the order `info` prints)
  EulerDeg pose_a, pose_b;   // bvhPose:  P = M(pose_a) * M(pose_b)
  EulerDeg fix_a, fix_b;     // axesFix:  F = M(fix_a) * M(fix_b)
  int line_number = 0;       // 1-based line in the file it was read from (0 when built)

  Mat3 Pose() const { return TorqueEulerMatrix(pose_a) * TorqueEulerMatrix(pose_b); }
  Mat3 Fix() const { return TorqueEulerMatrix(fix_a) * TorqueEulerMatrix(fix_b); }
};

struct Cfg {
  std::string comment;       // the first line (Torque always skips it), without '\n'
  std::vector<CfgLine> lines;
};

Status ParseCfg(std::string_view text, const std::string& file_name, Cfg* out);
Status ReadCfgFile(const std::string& path, Cfg* out);
// Exactly Torque's sscanf shape, one line per CfgLine, '\n' endings.
std::string WriteCfg(const Cfg& cfg);

// Torque's lookup: `<motion>.cfg` beside `<motion>.bvh`, else `default.cfg` in that
// folder; empty when neither exists.
std::string FindCfgForMotion(const std::string& motion_path);

}  // namespace bvhfit
