#include "src/bvh_clean.h"

#include <charconv>
#include <cmath>

#include <fmt/format.h>

namespace bvhfit {
namespace {

bool IsPositionChannel(BvhChannel c) { return c <= BvhChannel::kZposition; }
bool IsScaleChannel(BvhChannel c) { return c >= BvhChannel::kXscale; }

// The translation a non-root joint's channels give at `frame` (per the file's position mode).
Vec3 EffectiveTranslation(const RawBvh& bvh, const BvhJoint& joint, std::int64_t frame) {
  Vec3 t = joint.offset;
  const double* row = bvh.Row(frame);
  for (size_t k = 0; k < joint.channels.size(); ++k) {
    const BvhChannel c = joint.channels[k];
    if (!IsPositionChannel(c)) continue;
    const int axis = static_cast<int>(c);
    const double v = row[joint.first_column + static_cast<int>(k)];
    t[axis] = bvh.position_mode == PositionMode::kReplace ? v : joint.offset[axis] + v;
  }
  return t;
}

bool ParseIndex(const std::string& text, std::int64_t* value) {
  const char* b = text.data();
  const char* e = b + text.size();
  const auto r = std::from_chars(b, e, *value);
  return !text.empty() && r.ec == std::errc() && r.ptr == e;
}

}  // namespace

Status CleanBvh(const RawBvh& in, const BvhCleanOptions& options, RawBvh* out, BvhCleanReport* report) {
  if (options.decimals < 0 || options.decimals > 17) return Status::Error("--decimals: expected 0 to 17");
  if (!(options.epsilon >= 0.0) || !std::isfinite(options.epsilon)) {
    return Status::Error("--epsilon: expected a finite value >= 0");
  }
  *report = BvhCleanReport();
  report->position_error.assign(in.joints.size(), 0.0);
  const double rounding = 0.5 * std::pow(10.0, -options.decimals);
  const double tolerance = std::max(options.epsilon, rounding);
  const std::int64_t frames = in.num_frames;

  RawBvh result = in;
  result.values.clear();
  result.warnings.clear();
  result.num_columns = 0;
  // For each output joint: the input columns it keeps, in order.
  std::vector<std::vector<int>> kept_columns(in.joints.size());
  int folded_scale_joints = 0;
  for (size_t j = 0; j < in.joints.size(); ++j) {
    const BvhJoint& src = in.joints[j];
    BvhJoint& dst = result.joints[j];
    dst.channels.clear();
    const bool is_root = src.parent == kNoParent;
    bool has_positions = false;
    for (BvhChannel c : src.channels) has_positions |= IsPositionChannel(c);
    const bool fold_positions = !is_root && has_positions && !options.keep_positions;
    if (fold_positions && frames > 0) {
      Vec3 mean = Vec3::Zero();
      for (std::int64_t f = 0; f < frames; ++f) mean += EffectiveTranslation(in, src, f);
      mean /= static_cast<double>(frames);
      double max_error = 0.0;
      for (std::int64_t f = 0; f < frames; ++f) {
        max_error = std::max(max_error, (EffectiveTranslation(in, src, f) - mean).cwiseAbs().maxCoeff());
      }
      dst.offset = mean;
      report->position_error[j] = max_error;
      if (max_error <= tolerance) {
        ++report->folded_position_joints;
      } else {
        ++report->dropped_varying_position_joints;
        report->max_dropped_position_error = std::max(report->max_dropped_position_error, max_error);
        report->changes.push_back(fmt::format(
            "{}: position channels varied (by up to {:.6g} units); dropped them, OFFSET = their mean", src.name,
            max_error));
      }
    }
    for (size_t k = 0; k < src.channels.size(); ++k) {
      const BvhChannel c = src.channels[k];
      const int column = src.first_column + static_cast<int>(k);
      if (fold_positions && IsPositionChannel(c)) continue;
      if (IsScaleChannel(c)) {
        bool all_one = true;
        for (std::int64_t f = 0; f < frames && all_one; ++f) all_one = std::abs(in.Row(f)[column] - 1.0) <= tolerance;
        if (all_one) {
          ++report->dropped_scale_channels;
          continue;
        }
        ++folded_scale_joints;
      }
      dst.channels.push_back(c);
      kept_columns[j].push_back(column);
    }
    dst.first_column = result.num_columns;
    result.num_columns += static_cast<int>(dst.channels.size());
  }
  result.values.resize(static_cast<size_t>(frames) * static_cast<size_t>(result.num_columns));
  for (std::int64_t f = 0; f < frames; ++f) {
    const double* src_row = in.Row(f);
    double* dst_row = result.Row(f);
    for (size_t j = 0; j < in.joints.size(); ++j) {
      int column = result.joints[j].first_column;
      for (int src_column : kept_columns[j]) {
        double v = src_row[src_column];
        if (std::abs(v) < options.epsilon && v != 0.0) {
          v = 0.0;
          ++report->values_zeroed;
        }
        dst_row[column++] = v;
      }
    }
  }
  for (BvhJoint& joint : result.joints) {
    for (int k = 0; k < 3; ++k) {
      if (std::abs(joint.offset[k]) < options.epsilon) joint.offset[k] = 0.0;
    }
  }

  if (report->folded_position_joints > 0) {
    report->changes.insert(report->changes.begin(),
                           fmt::format("folded constant position channels of {} non-root joints into OFFSET "
                                       "(position mode {})",
                                       report->folded_position_joints, PositionModeName(in.position_mode)));
  }
  if (report->dropped_scale_channels > 0) {
    report->changes.push_back(fmt::format("dropped {} scale channels that were 1 on every frame",
                                          report->dropped_scale_channels));
  }
  if (folded_scale_joints > 0) {
    report->changes.push_back(fmt::format("kept {} scale channels that are not 1", folded_scale_joints));
  }
  if (report->values_zeroed > 0) {
    report->changes.push_back(fmt::format("set {} values with |v| < {:g} to 0", report->values_zeroed, options.epsilon));
  }
  report->changes.push_back(fmt::format("channels: {} -> {} per frame; numbers cut to {} decimals", in.num_columns,
                                        result.num_columns, options.decimals));
  if (in.num_frames != in.declared_frames) {
    report->changes.push_back(fmt::format("frame count: 'Frames: {}' corrected to the {} frames present",
                                          in.declared_frames, in.num_frames));
  }
  result.declared_frames = result.num_frames;
  *out = std::move(result);
  return Status::Ok();
}

Status ParseFrameRange(const std::string& text, std::int64_t num_frames, std::int64_t* first, std::int64_t* last) {
  const size_t colon = text.find(':');
  if (colon == std::string::npos) {
    return Status::Error(fmt::format("--frames '{}': expected A:B (0-based, inclusive)", text));
  }
  const std::string a = text.substr(0, colon), b = text.substr(colon + 1);
  *first = 0;
  *last = num_frames - 1;
  if (!a.empty() && !ParseIndex(a, first)) return Status::Error(fmt::format("--frames '{}': expected a frame index before ':'", text));
  if (!b.empty() && !ParseIndex(b, last)) return Status::Error(fmt::format("--frames '{}': expected a frame index after ':'", text));
  if (*first < 0 || *last < *first || *last >= num_frames) {
    return Status::Error(fmt::format("--frames '{}': expected 0 <= A <= B <= {} (the clip has {} frames)", text,
                                     num_frames - 1, num_frames));
  }
  return Status::Ok();
}

Status CropBvh(const RawBvh& in, std::int64_t first, std::int64_t last, RawBvh* out) {
  if (first < 0 || last < first || last >= in.num_frames) {
    return Status::Error(fmt::format("crop {}:{}: expected 0 <= A <= B < {}", first, last, in.num_frames));
  }
  RawBvh result;
  result.joints = in.joints;
  result.num_columns = in.num_columns;
  result.frame_time_s = in.frame_time_s;
  result.position_mode = in.position_mode;
  result.position_mode_detected = in.position_mode_detected;
  result.num_frames = last - first + 1;
  result.declared_frames = result.num_frames;
  result.values.assign(in.values.begin() + first * in.num_columns, in.values.begin() + (last + 1) * in.num_columns);
  *out = std::move(result);
  return Status::Ok();
}

}  // namespace bvhfit
