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

// Reads a cfg. The first line is always the comment (Torque skips it whatever it holds).
// Later lines follow Torque's sscanf shape `%d;%d;(%f,%f,%f);(%f,%f,%f);(%f,%f,%f);(%f,%f,%f);`
// but spaces/tabs around any token, CRLF endings and a missing final ';' are accepted.
// Blank lines and lines starting with '#' are skipped. Anything else that does not match
// is an error "file:line:column: expected ...".
Status ParseCfg(std::string_view text, const std::string& file_name, Cfg* out);
// One line after the comment line (without its '\n'), read exactly as ParseCfg reads it at
// 1-based `line_number`: `*is_bone_line` is false for blank and '#' lines. For readers
// that report every bad line (`check`) without re-reading the lines before it.
Status ParseCfgBodyLine(std::string_view line, const std::string& file_name, int line_number, CfgLine* out,
                        bool* is_bone_line);
Status ReadCfgFile(const std::string& path, Cfg* out);
// Exactly Torque's sscanf shape, one line per CfgLine, '\n' endings, angles with
// kCfgDecimals digits after the point (1e-4 degrees: far below any visible error, and
// short enough to read). The first line is cfg.comment (newlines flattened; "#" if empty).
constexpr int kCfgDecimals = 4;
std::string WriteCfg(const Cfg& cfg);

// What produced a cfg, recorded in its first (comment) line so a reader knows which C
// and scale the numbers assume.
struct CfgProvenance {
  std::string source;                    // source motion (file name)
  std::string target;                    // target rig (file name)
  Mat3 target_from_source_axes = Mat3::Identity();  // C
  double scale = 1.0;                    // target units per source unit
  std::string tool = "bvhfit";           // who wrote it
};
// "# bvhfit cfg; source=walk.bvh; target=Wizard.glb; C=[[-1,0,0],[0,0,1],[0,1,0]] (z-up, Torque); scale=0.01"
std::string MakeCfgComment(const CfgProvenance& provenance);
// Reads back what MakeCfgComment wrote (C and scale; names when present). False when the
// comment is not one of ours (a hand-written cfg): `out` is then untouched.
bool ParseCfgComment(const std::string& comment, CfgProvenance* out);

// Torque's lookup: `<motion>.cfg` beside `<motion>.bvh`, else `default.cfg` in that
// folder; empty when neither exists.
std::string FindCfgForMotion(const std::string& motion_path);

}  // namespace bvhfit
