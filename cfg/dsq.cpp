#include "cfg/dsq.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include <fmt/format.h>

#include "src/io.h"
#include "src/numeric.h"
#include "src/torque_names.h"

namespace bvhfit {
namespace {

// Little-endian byte sink, independent of the host's byte order.
class LeWriter {
 public:
  explicit LeWriter(std::string* out) : out_(out) {}
  void U32(std::uint32_t v) {
    for (int i = 0; i < 4; ++i) out_->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
  }
  void S32(std::int32_t v) { U32(static_cast<std::uint32_t>(v)); }
  void S16(std::int16_t v) {
    const auto u = static_cast<std::uint16_t>(v);
    out_->push_back(static_cast<char>(u & 0xff));
    out_->push_back(static_cast<char>(u >> 8));
  }
  void F32(double v) {
    const float f = static_cast<float>(v);
    std::uint32_t bits = 0;
    std::memcpy(&bits, &f, sizeof(bits));
    U32(bits);
  }
  // TSShape::writeName: S32 length, then the bytes.
  void Name(const std::string& name) {
    S32(static_cast<std::int32_t>(name.size()));
    out_->append(name);
  }
  // TSIntegerSet::write: a legacy 0, the number of words up to the last non-zero one, the words.
  void IntegerSet(const std::vector<int>& members) {
    std::vector<std::uint32_t> words;
    for (int m : members) {
      const std::size_t word = static_cast<std::size_t>(m) / 32;
      if (words.size() <= word) words.resize(word + 1, 0);
      words[word] |= 1u << (m % 32);
    }
    while (!words.empty() && words.back() == 0) words.pop_back();
    S32(0);
    S32(static_cast<std::int32_t>(words.size()));
    for (std::uint32_t w : words) U32(w);
  }

 private:
  std::string* out_;
};

std::int16_t QuatComponentToS16(double v) {
  // Torque's Quat16::set truncates; rounding halves the error and decodes the same way.
  const double scaled = std::round(v * 32767.0);
  return static_cast<std::int16_t>(std::max(-32767.0, std::min(32767.0, scaled)));
}

std::string FileStem(const std::string& path) {
  const std::size_t slash = path.find_last_of("/\\");
  std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  const std::size_t dot = base.find_last_of('.');
  if (dot != std::string::npos && dot > 0) base.resize(dot);
  return base;
}

bool DiffersFromDefault(const Vec3& t, const Vec3& shape_default) {
  return (t - shape_default).norm() > 1e-6 * (1.0 + shape_default.norm());
}

// Two keyframes at least (dsq.h: Torque reads the keyframe after the current one).
std::int64_t DsqKeyframeCount(const TargetMotion& motion) { return std::max<std::int64_t>(2, motion.num_frames); }

// What Torque's reader and its S32 counts accept: 1..kDsqMaxNodes distinct motion nodes
// with 1..254-byte names, a motion with frames and a positive frame time, and a name.
Status CheckDsqInput(const std::vector<DsqNode>& nodes, const TargetMotion& motion, const DsqOptions& options) {
  const int num_slots = static_cast<int>(nodes.size());
  if (num_slots < 1 || num_slots > kDsqMaxNodes) {
    return Status::Error(fmt::format("dsq: a sequence holds 1..{} nodes, this one has {}", kDsqMaxNodes, num_slots));
  }
  std::vector<bool> used(static_cast<size_t>(std::max(0, motion.num_nodes)), false);
  for (int s = 0; s < num_slots; ++s) {
    const int n = nodes[s].motion_node;
    if (n < 0 || n >= motion.num_nodes || used[n]) {
      return Status::Error(fmt::format("dsq: sequence node {} ('{}') names motion node {}; expected a distinct node "
                                       "0..{}", s, nodes[s].name, n, motion.num_nodes - 1));
    }
    used[n] = true;
    if (nodes[s].name.empty() || nodes[s].name.size() >= 255) {
      return Status::Error(fmt::format("dsq: node {} name '{}' must be 1..254 bytes (TSShape::readName)", s,
                                       nodes[s].name));
    }
  }
  if (motion.num_frames < 1) return Status::Error("dsq: the motion has no frames");
  if (motion.local.size() != static_cast<size_t>(motion.num_nodes) * static_cast<size_t>(motion.num_frames)) {
    return Status::Error(fmt::format("dsq: the motion holds {} transforms for {} frames x {} nodes",
                                     motion.local.size(), motion.num_frames, motion.num_nodes));
  }
  if (!(motion.frame_time_s > 0.0) || !std::isfinite(motion.frame_time_s)) {
    return Status::Error(fmt::format("dsq: frame time {} s is not positive", motion.frame_time_s));
  }
  // Torque stores keyframe offsets as S32 and counts of rotations * keyframes likewise.
  if (DsqKeyframeCount(motion) * num_slots > INT32_MAX / 8) {
    return Status::Error(fmt::format("dsq: {} frames x {} nodes is too large for Torque's S32 counts",
                                     motion.num_frames, num_slots));
  }
  if (options.sequence_name.empty() || options.sequence_name.size() >= 255) {
    return Status::Error(fmt::format("dsq: sequence name '{}' must be 1..254 bytes", options.sequence_name));
  }
  return Status::Ok();
}

// Keyframe `k` of `node` as stored: the local transform (a one-frame motion repeats its
// frame), or for blends relative to frame 0.
Transform DsqKeyframe(const DsqNode& node, const TargetMotion& motion, const DsqOptions& options, std::int64_t k) {
  const int n = node.motion_node;
  const Transform& t = motion.Frame(std::min(k, motion.num_frames - 1))[n];
  return options.blend ? motion.Frame(0)[n].Inverse() * t : t;
}

// The rotation keyframes, node-major, as Quat16.
Status WriteDsqRotations(const std::vector<DsqNode>& nodes, const std::vector<int>& slots, const TargetMotion& motion,
                         const DsqOptions& options, LeWriter& w) {
  const std::int64_t num_keyframes = DsqKeyframeCount(motion);
  w.S32(static_cast<std::int32_t>(slots.size() * num_keyframes));
  for (int slot : slots) {
    Quat previous = Quat::Identity();
    for (std::int64_t k = 0; k < num_keyframes; ++k) {
      // Torque's quaternion for rotation X is the standard one of X^T: the conjugate.
      Quat torque = DsqKeyframe(nodes[slot], motion, options, k).rotation.normalized().conjugate();
      if (!torque.coeffs().allFinite()) {
        return Status::Error(fmt::format("dsq: node {} ('{}') at frame {}: its rotation is not finite",
                                         nodes[slot].motion_node, nodes[slot].name,
                                         std::min(k, motion.num_frames - 1)));
      }
      // q and -q are the same rotation; keep neighbours in one hemisphere so Torque's
      // linear-then-normalise interpolation takes the short way.
      if (torque.dot(previous) < 0.0) torque.coeffs() = -torque.coeffs();
      previous = torque;
      w.S16(QuatComponentToS16(torque.x()));
      w.S16(QuatComponentToS16(torque.y()));
      w.S16(QuatComponentToS16(torque.z()));
      w.S16(QuatComponentToS16(torque.w()));
    }
  }
  return Status::Ok();
}

// The translation keyframes, node-major, as F32 triples.
Status WriteDsqTranslations(const std::vector<DsqNode>& nodes, const std::vector<int>& slots,
                            const TargetMotion& motion, const DsqOptions& options, LeWriter& w) {
  const std::int64_t num_keyframes = DsqKeyframeCount(motion);
  w.S32(static_cast<std::int32_t>(slots.size() * num_keyframes));
  for (int slot : slots) {
    for (std::int64_t k = 0; k < num_keyframes; ++k) {
      const Vec3 t = DsqKeyframe(nodes[slot], motion, options, k).translation;
      if (!FitsFloat32(t.x()) || !FitsFloat32(t.y()) || !FitsFloat32(t.z())) {
        return Status::Error(fmt::format("dsq: node {} ('{}') at frame {}: its translation ({:g}, {:g}, {:g}) does not "
                                         "fit Torque's F32 (magnitude at most {:g}); expected the source's positions "
                                         "times the scale within that range",
                                         nodes[slot].motion_node, nodes[slot].name,
                                         std::min(k, motion.num_frames - 1), t.x(), t.y(), t.z(),
                                         static_cast<double>(std::numeric_limits<float>::max())));
      }
      w.F32(t.x());
      w.F32(t.y());
      w.F32(t.z());
    }
  }
  return Status::Ok();
}

// The one sequence: its name, Sequence::write's fields and the eight integer sets.
Status WriteDsqSequence(const DsqTracks& tracks, const TargetMotion& motion, const DsqOptions& options, LeWriter& w) {
  w.S32(1);  // one sequence
  w.Name(options.sequence_name);
  std::uint32_t flags = 0;
  if (options.cyclic) flags |= kDsqFlagCyclic;
  if (options.blend) flags |= kDsqFlagBlend;
  // The duration is the source's: N frame times when cyclic, N - 1 (at least one) when not.
  const std::int64_t num_frames = motion.num_frames;
  const double intervals = options.cyclic ? static_cast<double>(num_frames)
                                          : static_cast<double>(std::max<std::int64_t>(1, num_frames - 1));
  if (!FitsFloat32(intervals * motion.frame_time_s)) {
    return Status::Error(fmt::format("dsq: the duration {:g} s does not fit Torque's F32",
                                     intervals * motion.frame_time_s));
  }
  w.U32(flags);
  w.S32(static_cast<std::int32_t>(DsqKeyframeCount(motion)));
  w.F32(intervals * motion.frame_time_s);  // duration, seconds
  w.S32(options.priority);
  w.S32(0);  // firstGroundFrame
  w.S32(0);  // numGroundFrames
  w.S32(0);  // baseRotation
  w.S32(0);  // baseTranslation
  w.S32(0);  // baseScale
  w.S32(0);  // baseObjectState
  w.S32(0);  // baseDecalState
  w.S32(0);  // firstTrigger
  w.S32(0);  // numTriggers
  w.F32(0.0);  // toolBegin
  w.IntegerSet(tracks.rotation_nodes);
  w.IntegerSet(tracks.translation_nodes);
  w.IntegerSet({});  // scale
  w.IntegerSet({});  // decals (deprecated)
  w.IntegerSet({});  // ifl materials (deprecated)
  w.IntegerSet({});  // visibility
  w.IntegerSet({});  // frame
  w.IntegerSet({});  // material frame
  return Status::Ok();
}

}  // namespace

Status DsqNodesForRig(const Rig& rig, std::vector<DsqNode>* nodes) {
  TorqueShape shape;
  if (Status s = TorqueShapeOfRig(rig, &shape); !s) return s;
  std::vector<Transform> defaults;
  if (Status s = TorqueDefaultLocal(rig, &defaults); !s) return s;
  nodes->clear();
  for (const TorqueShapeNode& n : shape.nodes) {  // the shape's order
    if (n.rig_node < 0) continue;
    nodes->push_back(DsqNode{n.rig_node, n.name, defaults[n.rig_node]});
  }
  if (nodes->empty()) {
    return Status::Error(fmt::format("{}: none of the rig's nodes is a node of the shape Torque loads from it", rig.path));
  }
  return Status::Ok();
}

DsqTracks ChooseDsqTracks(const std::vector<DsqNode>& nodes, const TargetMotion& motion) {
  DsqTracks tracks;
  for (int s = 0; s < static_cast<int>(nodes.size()); ++s) {
    const int n = nodes[s].motion_node;
    tracks.rotation_nodes.push_back(s);
    bool moves = n == motion.translation_node;
    for (std::int64_t f = 0; f < motion.num_frames && !moves; ++f) {
      moves = DiffersFromDefault(motion.Frame(f)[n].translation, nodes[s].shape_default.translation);
    }
    if (moves) tracks.translation_nodes.push_back(s);
  }
  return tracks;
}

// The file in dsq.h's layout order; a step that finds a value Torque cannot hold stops
// it, and the bytes written so far are not a file.
Status EncodeDsq(const std::vector<DsqNode>& nodes, const TargetMotion& motion, const DsqOptions& options,
                 std::string* bytes) {
  if (Status s = CheckDsqInput(nodes, motion, options); !s) return s;
  const DsqTracks tracks = ChooseDsqTracks(nodes, motion);
  bytes->clear();
  LeWriter w(bytes);
  w.S32(kDsqVersion);
  w.S32(static_cast<std::int32_t>(nodes.size()));
  for (const DsqNode& node : nodes) w.Name(node.name);
  w.S32(0);  // legacy object count
  w.S32(0);  // objects in the exporting shape (we export no meshes)
  if (Status s = WriteDsqRotations(nodes, tracks.rotation_nodes, motion, options, w); !s) return s;
  if (Status s = WriteDsqTranslations(nodes, tracks.translation_nodes, motion, options, w); !s) return s;
  w.S32(0);  // uniform scales
  w.S32(0);  // aligned scales
  w.S32(0);  // arbitrary scales
  w.S32(0);  // ground frames
  w.S32(0);  // object states
  if (Status s = WriteDsqSequence(tracks, motion, options, w); !s) return s;
  w.S32(0);  // triggers
  return Status::Ok();
}

Status WriteDsqFile(const std::string& path, const std::vector<DsqNode>& nodes, const TargetMotion& motion,
                    const DsqOptions& options) {
  DsqOptions named = options;
  if (named.sequence_name.empty()) named.sequence_name = FileStem(path);
  std::string bytes;
  Status status = EncodeDsq(nodes, motion, named, &bytes);
  if (!status.ok()) return Status::Error(path + ": " + status.message());
  return WriteFileAtomic(path, bytes);
}

}  // namespace bvhfit
