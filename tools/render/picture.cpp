// Pictures from motion files: frame selection, axes, and the scenes `render`, `retarget
// --picture` and `check --picture` draw.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "cfg/bone_measure.h"
#include "cfg/foot_ground.h"
#include "cfg/limb_error.h"
#include "src/bvh_axes.h"
#include "src/io.h"
#include "src/rig_measure.h"
#include "tools/render/render.h"
#include "tools/render/mesh.h"

namespace bvhfit::render {
namespace {

constexpr int kSheetFrames = 8;        // automatic frames across a contact sheet
constexpr double kGifTargetFps = 25.0; // automatic GIF rate (GIF delays are 1/100 s)
constexpr int kGifMaxFrames = 400;     // automatic cap, keeps a long clip's GIF a few MB

bool ParseInt64(const std::string& text, std::int64_t* out) {
  if (text.empty()) return false;
  const char* begin = text.data();
  const char* end = begin + text.size();
  if (*begin == '+') ++begin;
  const auto [ptr, ec] = std::from_chars(begin, end, *out);
  return ec == std::errc() && ptr == end;
}

std::string BaseName(const std::string& path) { return std::filesystem::path(path).filename().string(); }

// Height of a scene track over the given poses, measured along `up` in drawing units.
double TrackHeight(const Skeleton& skeleton, const std::vector<std::vector<Transform>>& poses, const Mat3& m,
                   UpAxis up) {
  double height = 0.0;
  for (const std::vector<Transform>& pose : poses) {
    std::vector<Vec3> points = PosePoints(skeleton, pose);
    for (Vec3& p : points) p = m * p;
    height = std::max(height, HeightAlong(points, up));
  }
  return height;
}

// Keeps the shared camera useful when the two skeletons' sizes disagree wildly (a cfg scale
// of 1 between inches and metres): draws the source at the target's height and says so.
// Returns the factor applied (1 when none).
double MatchSourceHeight(Scene* scene, UpAxis up) {
  if (scene->tracks.size() != 2) return 1.0;
  Track& source = scene->tracks[0];
  const Track& target = scene->tracks[1];
  const double hs = TrackHeight(source.skeleton, source.world_from_joint, source.scale * source.drawing_from_track_axes, up);
  const double ht = TrackHeight(target.skeleton, target.world_from_joint, target.scale * target.drawing_from_track_axes, up);
  if (hs <= 0 || ht <= 0) return 1.0;
  const double ratio = ht / hs;
  if (ratio > 1.0 / 3.0 && ratio < 3.0) return 1.0;
  source.scale *= ratio;
  return ratio;
}

// IK controls and pole targets (RobotExpressive's PoleTarget.L) are rig machinery, not
// body parts: drawn, they are lines from the root to the knees that read as extra limbs.
bool IsRigHelperName(const std::string& name) {
  std::string lower;
  for (char c : name) lower.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  for (const char* word : {"pole", "ik_", "_ik", "ik.", ".ik", "ctrl", "control"}) {
    if (lower.find(word) != std::string::npos) return true;
  }
  return lower.rfind("ik", 0) == 0 && name.size() > 2 && std::isupper(static_cast<unsigned char>(name[2]));
}

}  // namespace

Status ParseFrameSelection(const std::string& text, FrameSelection* out) {
  FrameSelection sel;
  std::vector<std::string> parts;
  size_t start = 0;
  while (true) {
    const size_t colon = text.find(':', start);
    parts.push_back(text.substr(start, colon == std::string::npos ? std::string::npos : colon - start));
    if (colon == std::string::npos) break;
    start = colon + 1;
  }
  const std::string usage = fmt::format("--frames: expected A:B:STEP (integers, any part may be empty), got '{}'", text);
  if (parts.size() > 3) return Status::Error(usage);
  std::int64_t v = 0;
  if (!parts[0].empty()) {
    if (!ParseInt64(parts[0], &v)) return Status::Error(usage);
    sel.first = v;
  }
  if (parts.size() == 1) {
    if (parts[0].empty()) return Status::Error(usage);
    sel.end = sel.first == -1 ? INT64_MAX : sel.first + 1;  // a single frame
    sel.step = 1;
  }
  if (parts.size() >= 2 && !parts[1].empty()) {
    if (!ParseInt64(parts[1], &v)) return Status::Error(usage);
    sel.end = v;
  }
  if (parts.size() == 3 && !parts[2].empty()) {
    if (!ParseInt64(parts[2], &v) || v <= 0) {
      return Status::Error(fmt::format("--frames: STEP must be a positive integer, got '{}'", parts[2]));
    }
    sel.step = v;
  }
  *out = sel;
  return Status::Ok();
}

Status ResolveFrames(const FrameSelection& selection, std::int64_t num_frames, double frame_time_s, bool png,
                     std::vector<std::int64_t>* frames) {
  frames->clear();
  if (num_frames <= 0) return Status::Error("--frames: the clip has no frames");
  std::int64_t first = selection.first < 0 ? num_frames + selection.first : selection.first;
  std::int64_t end = selection.end == INT64_MAX ? num_frames
                     : selection.end < 0        ? num_frames + selection.end
                                                : std::min(selection.end, num_frames);
  if (first < 0 || first >= end) {
    return Status::Error(fmt::format("--frames: {}:{} selects none of the clip's {} frames (0..{})", selection.first,
                                     selection.end == INT64_MAX ? std::string() : std::to_string(selection.end),
                                     num_frames, num_frames - 1));
  }
  const std::int64_t span = end - first;
  if (selection.step > 0) {
    for (std::int64_t f = first; f < end; f += selection.step) frames->push_back(f);
  } else if (png) {
    // Evenly spaced, first and last frame included.
    const std::int64_t count = std::min<std::int64_t>(kSheetFrames, span);
    for (std::int64_t i = 0; i < count; ++i) {
      frames->push_back(count == 1 ? first : first + (i * (span - 1) + (count - 1) / 2) / (count - 1));
    }
  } else {
    const double fps = frame_time_s > 0 ? 1.0 / frame_time_s : 30.0;
    std::int64_t step = std::max<std::int64_t>(1, std::llround(fps / kGifTargetFps));
    step = std::max<std::int64_t>(step, (span + kGifMaxFrames - 1) / kGifMaxFrames);
    for (std::int64_t f = first; f < end; f += step) frames->push_back(f);
  }
  return Status::Ok();
}

std::vector<Vec3> PosePoints(const Skeleton& skeleton, const std::vector<Transform>& world_from_joint) {
  std::vector<Vec3> out;
  for (int j = 0; j < skeleton.size() && j < static_cast<int>(world_from_joint.size()); ++j) {
    out.push_back(world_from_joint[j].translation);
    if (j < static_cast<int>(skeleton.end_sites.size())) {
      for (const Vec3& e : skeleton.end_sites[j]) out.push_back(world_from_joint[j].Apply(e));
    }
  }
  return out;
}

double HeightAlong(const std::vector<Vec3>& points, UpAxis up) {
  if (points.empty()) return 0.0;
  const int axis = up == UpAxis::kY ? 1 : 2;
  double lo = points[0][axis], hi = lo;
  for (const Vec3& p : points) lo = std::min(lo, p[axis]), hi = std::max(hi, p[axis]);
  return hi - lo;
}

UpAxis DetectUpAxis(const std::vector<Vec3>& world_positions) {
  return HeightAlong(world_positions, UpAxis::kZ) > HeightAlong(world_positions, UpAxis::kY) ? UpAxis::kZ
                                                                                             : UpAxis::kY;
}

// Both tracks here are BVH: a Z-up one is read (--source-up) and written (a Z-up BVH target's
// C, src/rig_measure.h) with YUpFromZUp and its inverse, so drawing uses the same pair.
Mat3 AxesFromTo(UpAxis from, UpAxis to) {
  if (from == to) return Mat3::Identity();
  return to == UpAxis::kY ? YUpFromZUp() : Mat3(YUpFromZUp().transpose());
}

namespace {

std::vector<Transform> BvhWorld(const RawBvh& bvh, const Skeleton& skeleton, std::int64_t frame);

// The drawing axes are the target's: as asked, else glTF's Y (by specification) or the up
// the rig's rest pose shows (src/rig_measure.h). A wrong C then shows as a lying source.
UpAxis TargetUp(const Rig& target, PictureOptions::TargetUp choice) {
  if (choice == PictureOptions::TargetUp::kY) return UpAxis::kY;
  if (choice == PictureOptions::TargetUp::kZ) return UpAxis::kZ;
  if (target.format == "gltf") return UpAxis::kY;
  const Vec3 up = GuessUpAxis(target.skeleton);
  return std::abs(up.z()) > std::abs(up.y()) ? UpAxis::kZ : UpAxis::kY;
}

// For a source drawn alone: the up its first frame shows.
UpAxis SourceUp(const RawBvh& source, const Skeleton& source_skeleton, PictureOptions::TargetUp choice) {
  if (choice == PictureOptions::TargetUp::kY) return UpAxis::kY;
  if (choice == PictureOptions::TargetUp::kZ) return UpAxis::kZ;
  return DetectUpAxis(PosePoints(source_skeleton, BvhWorld(source, source_skeleton, 0)));
}

std::vector<Transform> BvhWorld(const RawBvh& bvh, const Skeleton& skeleton, std::int64_t frame) {
  std::vector<Transform> local, world;
  BvhFrameLocal(bvh, frame, &local);
  LocalToWorld(skeleton, local, &world);
  return world;
}

}  // namespace

// The ankle joints of the feet planted at `frame`.
static std::vector<int> PlantedJoints(const SourceContacts& contacts, std::int64_t frame) {
  std::vector<int> joints;
  for (const FootContacts& foot : contacts.feet) {
    if (InContact(foot.planted(), frame)) joints.push_back(foot.foot.ankle.joint);
  }
  return joints;
}

namespace {

// The GIF delay per sheet frame: --fps, else the clip's rate over the sampled step.
double GifFrameTime(const RawBvh& source, const std::vector<std::int64_t>& frames, const PictureOptions& options) {
  const double fps = source.frame_time_s > 0 ? 1.0 / source.frame_time_s : 30.0;
  const std::int64_t step = frames.size() > 1 ? frames[1] - frames[0] : 1;
  return options.gif_fps > 0 ? 1.0 / options.gif_fps : step / fps;
}

// The target's drawn joints: skin joints (not the Armature / Z_UP nodes above the skin),
// no IK helpers.
std::vector<bool> DrawnTargetJoints(const Rig& target) {
  std::vector<bool> drawn(target.skeleton.size(), true);
  const bool skin_known = static_cast<int>(target.is_skin_joint.size()) == target.skeleton.size() &&
                          std::count(target.is_skin_joint.begin(), target.is_skin_joint.end(), true) > 0;
  for (int j = 0; j < target.skeleton.size(); ++j) {
    drawn[j] = (!skin_known || target.is_skin_joint[j]) && !IsRigHelperName(target.skeleton.names[j]);
  }
  return drawn;
}

// The mapped roots (cfg targets with no driven ancestor) carry the root motion: both tracks
// follow the first, and the target hides their undriven ancestors (a glTF "Bone" left at
// the origin while the hips travel draws as a stretching line).
void FollowMappedRoot(const Skeleton& target, const Cfg& cfg, Track* src, Track* tgt) {
  std::vector<bool> driven(target.size(), false);
  std::vector<bool> source_mapped(src->skeleton.size(), false);
  for (const CfgLine& line : cfg.lines) driven[line.target] = true, source_mapped[line.source] = true;  // validated
  bool follow_is_source_root = false;
  for (const CfgLine& line : cfg.lines) {
    int a = target.parents[line.target];
    while (a != kNoParent && !driven[a]) a = target.parents[a];
    if (a != kNoParent) continue;
    // Follow the one that receives the root translation (cfg/apply.h): its source bone
    // has no mapped source ancestor. RobotExpressive's IK feet are roots too, but static.
    int s = src->skeleton.parents[line.source];
    while (s != kNoParent && !source_mapped[s]) s = src->skeleton.parents[s];
    if (tgt->follow_joint < 0 || (s == kNoParent && !follow_is_source_root)) {
      tgt->follow_joint = line.target;
      src->follow_joint = line.source;
      follow_is_source_root = s == kNoParent;
    }
    for (int u = target.parents[line.target]; u != kNoParent; u = target.parents[u]) tgt->drawn[u] = false;
  }
  if (std::count(tgt->drawn.begin(), tgt->drawn.end(), true) == 0) tgt->drawn.clear();
}

// The per-cell number: the bone measure (cfg/bone_measure.h) of the pairs asked, else of
// the cfg's lines without roles, against the source's zero pose.
std::vector<BoneMeasureSpec> PictureMeasures(const RawBvh& source, const Skeleton& source_skeleton, const Rig& target,
                                             const Cfg& cfg, const Mat3& target_from_source_axes,
                                             const PictureOptions& options) {
  BoneMeasureInput measure;
  measure.source = &source_skeleton;
  measure.target = &target.skeleton;
  measure.source_reference_world = RestWorld(source_skeleton);
  measure.target_rest_world = RestWorld(target.skeleton);
  measure.target_from_source_axes = target_from_source_axes;
  measure.pairs = options.measure_pairs;
  measure.source_turns = SourceJointsThatTurn(source);
  if (measure.pairs.empty()) {
    for (const CfgLine& line : cfg.lines) measure.pairs.push_back(MeasuredPair{line.source, line.target, ""});
  }
  return BuildBoneMeasures(measure);
}

// Both tracks' poses at the sheet frames, the target's as ApplyFrame gives them (with every
// hook of `apply`), and the mean bone error per frame.
void AddRetargetFrames(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& apply,
                       const std::vector<BoneMeasureSpec>& specs, const std::vector<std::int64_t>& frames,
                       const SourceContacts* contacts, Track* src, Track* tgt, Scene* scene) {
  std::vector<Transform> target_local, target_world;
  std::vector<double> bone_errors;
  for (std::int64_t f : frames) {
    const std::vector<Transform> source_world = BvhWorld(source, src->skeleton, f);
    ApplyFrame(source, target, cfg, apply, f, &target_local);
    LocalToWorld(target.skeleton, target_local, &target_world);
    BoneErrorsDeg(specs, apply.target_from_source_axes, source_world, target_world, &bone_errors);
    scene->error_deg.push_back(MeanFiniteDeg(bone_errors));
    src->world_from_joint.push_back(source_world);
    tgt->world_from_joint.push_back(target_world);
    scene->frame_numbers.push_back(f);
    if (contacts) src->planted.push_back(PlantedJoints(*contacts, f));
  }
}

// The source row's caption, saying so when MatchSourceHeight redrew it at another scale.
std::string SourceLabel(const std::string& source_name, const Track& src, double cfg_scale, double extra) {
  if (extra == 1.0) return fmt::format("source  {}  ({} joints, x{:.3g})", source_name, src.skeleton.size(), cfg_scale);
  return fmt::format("source  {}  ({} joints, x{:.3g}; the cfg's x{:.3g} is {:.2g}x the target)", source_name,
                     src.skeleton.size(), src.scale, cfg_scale, 1.0 / extra);
}

}  // namespace

Status BuildRetargetScene(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& apply,
                          const PictureOptions& options, Scene* out) {
  const std::string cfg_name = options.cfg_name.empty() ? "cfg" : options.cfg_name;
  if (Status s = ValidateCfg(cfg, source, target, cfg_name); !s) return s;
  std::vector<std::int64_t> frames;
  if (Status s = ResolveFrames(options.frames, source.num_frames, source.frame_time_s, !options.gif, &frames);
      !s.ok()) {
    return s;
  }
  const std::string source_name = options.source_name.empty() ? "source" : options.source_name;
  const std::string target_name = options.target_name.empty() ? BaseName(target.path) : options.target_name;
  Scene scene;
  scene.up = TargetUp(target, options.target_up);
  Track src;
  src.skeleton = BvhSkeleton(source);
  src.drawing_from_track_axes = apply.target_from_source_axes;
  src.scale = apply.scale > 0 && std::isfinite(apply.scale) ? apply.scale : 1.0;
  Track tgt;
  tgt.skeleton = target.skeleton;
  tgt.drawn = DrawnTargetJoints(target);
  FollowMappedRoot(target.skeleton, cfg, &src, &tgt);
  if (options.mesh) {
    auto mesh = std::make_shared<SkinnedMesh>();
    if (Status s = LoadSkinnedMesh(target, mesh.get()); !s) return s;
    tgt.mesh = std::move(mesh);
    if (apply.feet) tgt.floor_height = apply.feet->floor;
  }
  tgt.label = fmt::format("target  {}  + {}  ({} lines)", target_name, BaseName(cfg_name), cfg.lines.size());
  const std::vector<BoneMeasureSpec> specs =
      PictureMeasures(source, src.skeleton, target, cfg, apply.target_from_source_axes, options);
  AddRetargetFrames(source, target, cfg, apply, specs, frames, options.contacts, &src, &tgt, &scene);
  const double fps = source.frame_time_s > 0 ? 1.0 / source.frame_time_s : 30.0;
  scene.gif_frame_time_s = GifFrameTime(source, frames, options);
  scene.title = fmt::format("{} -> {}   view {}   {} fps", source_name, target_name, ViewName(options.render.view),
                            fmt::format("{:g}", std::round(fps * 100) / 100));
  scene.tracks.push_back(std::move(src));
  scene.tracks.push_back(std::move(tgt));
  const double cfg_scale = scene.tracks[0].scale;
  const double extra = MatchSourceHeight(&scene, scene.up);
  scene.tracks[0].label = SourceLabel(source_name, scene.tracks[0], cfg_scale, extra);
  *out = std::move(scene);
  return Status::Ok();
}

Status BuildOutputScene(const RawBvh& source, const RawBvh& output, const PictureOptions& options, Scene* out) {
  const std::int64_t num_frames = std::min(source.num_frames, output.num_frames);
  std::vector<std::int64_t> frames;
  if (Status s = ResolveFrames(options.frames, num_frames, source.frame_time_s, !options.gif, &frames); !s.ok()) {
    return s;
  }
  Scene scene;
  Track src, dst;
  src.skeleton = BvhSkeleton(source);
  dst.skeleton = BvhSkeleton(output);
  const UpAxis source_up = DetectUpAxis(PosePoints(src.skeleton, BvhWorld(source, src.skeleton, 0)));
  if (options.target_up == PictureOptions::TargetUp::kAuto) {
    scene.up = DetectUpAxis(PosePoints(dst.skeleton, BvhWorld(output, dst.skeleton, 0)));
  } else {
    scene.up = options.target_up == PictureOptions::TargetUp::kZ ? UpAxis::kZ : UpAxis::kY;
  }
  src.drawing_from_track_axes = AxesFromTo(source_up, scene.up);
  const std::string source_name = options.source_name.empty() ? "source" : options.source_name;
  const std::string target_name = options.target_name.empty() ? "output" : options.target_name;
  src.label = fmt::format("source  {}  ({} joints)", source_name, src.skeleton.size());
  dst.label = fmt::format("output  {}  ({} joints)", target_name, dst.skeleton.size());
  for (std::int64_t f : frames) {
    src.world_from_joint.push_back(BvhWorld(source, src.skeleton, f));
    dst.world_from_joint.push_back(BvhWorld(output, dst.skeleton, f));
    scene.frame_numbers.push_back(f);
  }
  // No cfg, so no shared length scale: draw both at the output's height.
  const double hs = TrackHeight(src.skeleton, src.world_from_joint, src.drawing_from_track_axes, scene.up);
  const double ho = TrackHeight(dst.skeleton, dst.world_from_joint, Mat3::Identity(), scene.up);
  if (hs > 0 && ho > 0) src.scale = ho / hs;
  scene.gif_frame_time_s = GifFrameTime(source, frames, options);
  scene.title = fmt::format("{} -> {}   view {}", source_name, target_name, ViewName(options.render.view));
  if (source.num_frames != output.num_frames) {
    scene.title += fmt::format("   (frames differ: {} vs {})", source.num_frames, output.num_frames);
  }
  scene.tracks.push_back(std::move(src));
  scene.tracks.push_back(std::move(dst));
  *out = std::move(scene);
  return Status::Ok();
}

Status BuildSourceScene(const RawBvh& source, const PictureOptions& options, Scene* out) {
  std::vector<std::int64_t> frames;
  if (Status s = ResolveFrames(options.frames, source.num_frames, source.frame_time_s, !options.gif, &frames);
      !s.ok()) {
    return s;
  }
  Scene scene;
  Track src;
  src.skeleton = BvhSkeleton(source);
  scene.up = SourceUp(source, src.skeleton, options.target_up);
  const std::string source_name = options.source_name.empty() ? "source" : options.source_name;
  src.label = fmt::format("source  {}  ({} joints)", source_name, src.skeleton.size());
  for (std::int64_t f : frames) {
    src.world_from_joint.push_back(BvhWorld(source, src.skeleton, f));
    scene.frame_numbers.push_back(f);
    if (options.contacts) src.planted.push_back(PlantedJoints(*options.contacts, f));
  }
  const double fps = source.frame_time_s > 0 ? 1.0 / source.frame_time_s : 30.0;
  scene.gif_frame_time_s = GifFrameTime(source, frames, options);
  scene.title = fmt::format("{}   view {}   {:g} fps", source_name, ViewName(options.render.view),
                            std::round(fps * 100) / 100);
  scene.tracks.push_back(std::move(src));
  *out = std::move(scene);
  return Status::Ok();
}

Status WriteRetargetPicture(const std::string& png_path, const RawBvh& source, const Rig& target, const Cfg& cfg,
                            const ApplyOptions& options, const PictureOptions& picture) {
  PictureOptions p = picture;
  const std::string ext = std::filesystem::path(png_path).extension().string();
  p.gif = ext == ".gif" || ext == ".GIF";
  Scene scene;
  if (Status s = BuildRetargetScene(source, target, cfg, options, p, &scene); !s.ok()) return s;
  return RenderToFile(scene, p.render, png_path);
}

Status CheckPicturePath(const std::string& picture_path, const std::vector<std::string>& inputs) {
  std::string ext = std::filesystem::path(picture_path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".png" && ext != ".gif") {
    return Status::Error(fmt::format("--picture {}: expected a file ending in .png or .gif", picture_path));
  }
  return CheckOutputNotInput(picture_path, inputs);
}

ApplyOptions PictureApplyOptions(const Cfg& cfg, const RawBvh& source, const Rig& target, const Mat3& fallback_axes) {
  ApplyOptions apply;
  apply.target_from_source_axes = fallback_axes;
  CfgProvenance provenance;
  const bool recorded = ParseCfgComment(cfg.comment, &provenance);
  const Mat3& c = provenance.target_from_source_axes;
  if (recorded && (c * c.transpose() - Mat3::Identity()).norm() < 1e-3 && c.determinant() > 0) {
    apply.target_from_source_axes = c;
  }
  if (recorded && provenance.scale > 0 && std::isfinite(provenance.scale)) {
    apply.scale = provenance.scale;
  } else {
    const Skeleton source_skeleton = BvhSkeleton(source);
    const double source_leg = EstimateLegLength(source_skeleton, GuessUpAxis(source_skeleton));
    const double target_leg = EstimateLegLength(target.skeleton, GuessUpAxis(target.skeleton));
    apply.scale = source_leg > 0 && target_leg > 0 ? target_leg / source_leg : 1.0;
  }
  return apply;
}

namespace {

// What both entry points do once the cfg is read: classic or not, the caller's output motion
// (the one its apply uses, so the picture shows what is written), then the picture.
Status WriteOutputPicture(const std::string& picture_path, const RawBvh& source, const Rig& rig, const Cfg& cfg,
                          ApplyOptions apply, bool classic, const OutputMotion& motion, const MeasurePairsOf& pairs_of,
                          const std::string& source_name, const std::string& cfg_path) {
  apply.classic = classic;
  if (motion) {
    if (Status s = motion(source, rig, cfg, &apply); !s.ok()) return s;
  }
  PictureOptions picture;
  picture.source_name = BaseName(source_name);
  picture.cfg_name = cfg_path;
  if (pairs_of) picture.measure_pairs = pairs_of(BvhSkeleton(source), rig.skeleton, cfg);
  return WriteRetargetPicture(picture_path, source, rig, cfg, apply, picture);
}

}  // namespace

Status WriteRetargetPictureFromFiles(const std::string& picture_path, const std::string& source_path,
                                     const std::string& rig_path, const RigLoadOptions& rig_options,
                                     const std::string& cfg_path, bool classic, const std::string& source_up,
                                     const OutputMotion& motion, const MeasurePairsOf& pairs_of) {
  if (Status s = CheckPicturePath(picture_path, {source_path, rig_path, cfg_path}); !s) return s;
  RawBvh source;
  if (Status s = ReadBvhFile(source_path, BvhReadOptions{}, &source); !s) return s;
  if (Status s = ApplySourceUp(source_up, &source); !s) return s;
  Rig rig;
  if (Status s = LoadRig(rig_path, rig_options, &rig); !s) return s;
  if (Status s = CheckOutputNotInput(picture_path, rig.files); !s) return s;
  Cfg cfg;
  if (Status s = ReadCfgFile(cfg_path, &cfg); !s) return s;
  const ApplyOptions apply = PictureApplyOptions(cfg, source, rig, GuessTargetFromSourceAxes(rig));
  return WriteOutputPicture(picture_path, source, rig, cfg, apply, classic, motion, pairs_of, source_path, cfg_path);
}

Status WriteRetargetPictureFromCfgText(const std::string& picture_path, const RawBvh& source, const Rig& target,
                                       const std::string& cfg_text, const std::string& cfg_path,
                                       const Mat3& target_from_source_axes, bool classic,
                                       const std::string& source_name, const OutputMotion& motion,
                                       const MeasurePairsOf& pairs_of) {
  Cfg cfg;
  if (Status s = ParseCfg(cfg_text, cfg_path, &cfg); !s) return s;
  ApplyOptions apply = PictureApplyOptions(cfg, source, target, target_from_source_axes);
  apply.target_from_source_axes = target_from_source_axes;
  return WriteOutputPicture(picture_path, source, target, cfg, apply, classic, motion, pairs_of, source_name,
                            cfg_path);
}

}  // namespace bvhfit::render
