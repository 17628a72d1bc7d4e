#include "cfg/dsq.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include <fmt/format.h>

#include "src/io.h"
#include "src/numeric.h"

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

}  // namespace

DsqTracks ChooseDsqTracks(const TargetMotion& motion) {
  DsqTracks tracks;
  for (int n = 0; n < motion.num_nodes; ++n) {
    tracks.rotation_nodes.push_back(n);
    bool moves = n == 0;
    for (std::int64_t f = 1; f < motion.num_frames && !moves; ++f) {
      const Vec3 d = motion.Frame(f)[n].translation - motion.Frame(0)[n].translation;
      moves = d.cwiseAbs().maxCoeff() > 1e-6;
    }
    if (moves) tracks.translation_nodes.push_back(n);
  }
  return tracks;
}

Status EncodeDsq(const std::vector<std::string>& node_names, const TargetMotion& motion,
                 const DsqOptions& options, std::string* bytes) {
  if (static_cast<int>(node_names.size()) != motion.num_nodes) {
    return Status::Error(fmt::format("dsq: {} node names for a motion of {} nodes", node_names.size(),
                                     motion.num_nodes));
  }
  if (motion.num_nodes < 1 || motion.num_nodes > kDsqMaxNodes) {
    return Status::Error(fmt::format("dsq: a sequence holds 1..{} nodes, this rig has {}", kDsqMaxNodes,
                                     motion.num_nodes));
  }
  if (motion.num_frames < 1) return Status::Error("dsq: the motion has no frames");
  if (!(motion.frame_time_s > 0.0) || !std::isfinite(motion.frame_time_s)) {
    return Status::Error(fmt::format("dsq: frame time {} s is not positive", motion.frame_time_s));
  }
  // Torque stores keyframe offsets as S32 and counts of rotations * keyframes likewise.
  if (motion.num_frames * motion.num_nodes > INT32_MAX / 8) {
    return Status::Error(fmt::format("dsq: {} frames x {} nodes is too large for Torque's S32 counts",
                                     motion.num_frames, motion.num_nodes));
  }
  for (std::size_t i = 0; i < node_names.size(); ++i) {
    if (node_names[i].empty() || node_names[i].size() >= 255) {
      return Status::Error(fmt::format("dsq: node {} name '{}' must be 1..254 bytes (TSShape::readName)", i,
                                       node_names[i]));
    }
  }
  if (options.sequence_name.empty() || options.sequence_name.size() >= 255) {
    return Status::Error(fmt::format("dsq: sequence name '{}' must be 1..254 bytes", options.sequence_name));
  }

  const DsqTracks tracks = ChooseDsqTracks(motion);
  const std::int64_t num_frames = motion.num_frames;
  // The keyframe as stored: the local transform, or for blends relative to frame 0.
  auto keyframe = [&](std::int64_t f, int n) {
    const Transform& t = motion.Frame(f)[n];
    return options.blend ? motion.Frame(0)[n].Inverse() * t : t;
  };

  bytes->clear();
  LeWriter w(bytes);
  w.S32(kDsqVersion);
  w.S32(motion.num_nodes);
  for (const std::string& name : node_names) w.Name(name);
  w.S32(0);  // legacy object count
  w.S32(0);  // objects in the exporting shape (we export no meshes)

  w.S32(static_cast<std::int32_t>(tracks.rotation_nodes.size() * num_frames));
  for (int n : tracks.rotation_nodes) {
    Quat previous = Quat::Identity();
    for (std::int64_t f = 0; f < num_frames; ++f) {
      // Torque's quaternion for rotation X is the standard one of X^T: the conjugate.
      Quat torque = keyframe(f, n).rotation.normalized().conjugate();
      if (!torque.coeffs().allFinite()) {
        return Status::Error(fmt::format("dsq: node {} ('{}') at frame {}: its rotation is not finite", n,
                                         node_names[n], f));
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
  w.S32(static_cast<std::int32_t>(tracks.translation_nodes.size() * num_frames));
  for (int n : tracks.translation_nodes) {
    for (std::int64_t f = 0; f < num_frames; ++f) {
      const Vec3 t = keyframe(f, n).translation;
      if (!FitsFloat32(t.x()) || !FitsFloat32(t.y()) || !FitsFloat32(t.z())) {
        return Status::Error(fmt::format("dsq: node {} ('{}') at frame {}: its translation ({:g}, {:g}, {:g}) does not "
                                         "fit Torque's F32 (magnitude at most {:g}); expected the source's positions "
                                         "times the scale within that range",
                                         n, node_names[n], f, t.x(), t.y(), t.z(),
                                         static_cast<double>(std::numeric_limits<float>::max())));
      }
      w.F32(t.x());
      w.F32(t.y());
      w.F32(t.z());
    }
  }
  w.S32(0);  // uniform scales
  w.S32(0);  // aligned scales
  w.S32(0);  // arbitrary scales
  w.S32(0);  // ground frames
  w.S32(0);  // object states

  w.S32(1);  // one sequence
  w.Name(options.sequence_name);
  std::uint32_t flags = 0;
  if (options.cyclic) flags |= kDsqFlagCyclic;
  if (options.blend) flags |= kDsqFlagBlend;
  const double intervals = options.cyclic ? static_cast<double>(num_frames)
                                          : static_cast<double>(std::max<std::int64_t>(1, num_frames - 1));
  if (!FitsFloat32(intervals * motion.frame_time_s)) {
    return Status::Error(fmt::format("dsq: the duration {:g} s does not fit Torque's F32",
                                     intervals * motion.frame_time_s));
  }
  w.U32(flags);
  w.S32(static_cast<std::int32_t>(num_frames));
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
  w.S32(0);  // triggers
  return Status::Ok();
}

Status WriteDsqFile(const std::string& path, const std::vector<std::string>& node_names,
                    const TargetMotion& motion, const DsqOptions& options) {
  DsqOptions named = options;
  if (named.sequence_name.empty()) named.sequence_name = FileStem(path);
  std::string bytes;
  Status status = EncodeDsq(node_names, motion, named, &bytes);
  if (!status.ok()) return Status::Error(path + ": " + status.message());
  return WriteFileAtomic(path, bytes);
}

}  // namespace bvhfit
