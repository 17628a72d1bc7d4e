// Foot contacts of a source motion (issue 20): when each foot stands on the floor.
//
// A foot is followed at two points: its ankle (the foot joint itself) and its toe (the toe
// joint, else the foot's End Site). A point is planted while it is both low and slow:
//  - low: its height above the source's floor, minus the height the point has when the
//    foot stands flat (its clearance: an ankle sits a few centimetres above the floor), is
//    below `height_leg_lengths` leg lengths;
//  - slow: its speed (3D, a central difference over about 1/50 s) is below
//    `speed_leg_lengths_per_s` leg lengths per second.
// Hysteresis: once planted, a point stays planted until one of them exceeds
// `release_factor` times its threshold, so a noisy signal does not chatter. Intervals
// shorter than `min_duration_s` are dropped.
//
// The floor is the motion's own: the 2nd percentile over frames of the lowest foot point
// (mocap floors are rarely at 0, and one glitched frame must not move it). A point's
// clearance is the 5th percentile of its height above that floor. Heights along +Y: the
// source is Y-up after `--source-up` (src/bvh_axes.h). Leg lengths come from the caller
// (src/rig_measure.h EstimateLegLength), in source units.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "src/bvh.h"
#include "src/conventions.h"
#include "src/status.h"

namespace bvhfit {

struct BvhLocalFrames;  // src/bvh_frames.h

// A point fixed to a source joint: world_from_joint * local (local in the joint's frame).
struct FootPoint {
  int joint = -1;
  Vec3 local = Vec3::Zero();
};

// One foot of the source: its ankle and toe points. toe.joint == -1 when the foot has
// neither a toe joint nor an End Site (then only the ankle is followed).
struct SourceFoot {
  std::string name;  // "left", "right"
  FootPoint ankle, toe;
};

struct ContactThresholds {
  double height_leg_lengths = 0.03;
  double speed_leg_lengths_per_s = 0.35;
  double release_factor = 1.5;
  double min_duration_s = 0.1;
};

// Frames first..last, inclusive.
struct ContactInterval {
  std::int64_t first = 0, last = 0;
  std::int64_t frames() const { return last - first + 1; }
};

// The core rule on plain signals, per frame: height above the point's own planted height
// (leg lengths) and speed (leg lengths per second). Equal sizes; frame_time_s > 0.
std::vector<ContactInterval> DetectContacts(const std::vector<double>& height_leg_lengths,
                                            const std::vector<double>& speed_leg_lengths_per_s, double frame_time_s,
                                            const ContactThresholds& thresholds);

// Speeds (units per second) of a sampled path by central differences over `half_window`
// frames on each side (clamped at the ends). Same size as `positions`.
std::vector<double> PathSpeeds(const std::vector<Vec3>& positions, double frame_time_s, int half_window);

struct FootContacts {
  std::string name;
  SourceFoot foot;
  double ankle_clearance = 0.0, toe_clearance = 0.0;  // source units above the floor
  std::vector<ContactInterval> ankle, toe;
  // The frames the foot is held for planting (--feet plant): the ankle's intervals.
  const std::vector<ContactInterval>& planted() const { return ankle; }
  // The ankle point's source-world position at every frame as DetectSourceContacts found it
  // (FootPointPaths), kept so that the root path and follow (which need the same path) do
  // not walk the source's frames again. Empty in contacts made otherwise: see AnklePath.
  std::vector<Vec3> ankle_path;
};

struct SourceContacts {
  double leg_length = 0.0;    // source units
  double floor_height = 0.0;  // source units along +Y
  double frame_time_s = 0.0;
  std::int64_t frames = 0;
  ContactThresholds thresholds;
  std::vector<FootContacts> feet;
};

// Every frame of `source` (a whole read, Y-up). Fails when leg_length is not positive or
// a foot joint is out of range; an empty `feet` gives no feet.
// `frames` (optional): MakeBvhLocalFrames(source), made beforehand; read instead of the
// channels (the same contacts).
Status DetectSourceContacts(const RawBvh& source, const std::vector<SourceFoot>& feet, double leg_length,
                            const ContactThresholds& thresholds, SourceContacts* out,
                            const BvhLocalFrames* frames = nullptr);

// World positions of the points of `feet` for every frame: out[foot][0 = ankle, 1 = toe][frame].
// A toe without a joint repeats the ankle. `frames` as for DetectSourceContacts.
std::vector<std::vector<std::vector<Vec3>>> FootPointPaths(const RawBvh& source, const std::vector<SourceFoot>& feet,
                                                           const BvhLocalFrames* frames = nullptr);

// The ankle path of `foot` on `source`: foot.ankle_path when it has one per frame, else
// FootPointPaths(source, {foot.foot})[0][0]; the same numbers either way.
std::vector<Vec3> AnklePath(const RawBvh& source, const FootContacts& foot);

// Whether `frame` lies in one of `intervals` (sorted, as DetectContacts makes them).
bool InContact(const std::vector<ContactInterval>& intervals, std::int64_t frame);

// The p-quantile (0..1) of `values` (copied); NaN when empty.
double Quantile(std::vector<double> values, double p);

}  // namespace bvhfit
