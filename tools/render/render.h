// Pictures of what a retarget did: a PNG contact sheet (one row per skeleton, N frames
// across) and a looping GIF (the skeletons side by side), drawn with Cairo and encoded
// with Cairo's PNG writer and giflib. The drawing runs in the module libbvhfit_draw.so
// (src/module.h, tools/render/draw/), loaded by the first picture.
//
// Two layers:
//  - Drawing (Scene, RenderPng, RenderGif): skeletons plus per-frame world poses, already
//    sampled. Knows nothing about cfgs.
//  - Pictures (BuildRetargetScene, WriteRetargetPicture, ...): turn a BVH + rig + cfg (or a
//    BVH + retargeted BVH) into a Scene, with the per-frame mean limb-direction error.
//
// Everything is drawn in the TARGET's axes ("drawing axes", Y-up or Z-up); a track's own
// coordinates are taken there by `drawing_from_track_axes` and `scale` (for the source:
// the C of src/conventions.h and the cfg's length scale). Conventions: src/conventions.h.
#pragma once

#include "cfg/bone_measure.h"
#include "src/skinned_mesh.h"

#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cfg/apply.h"
#include "cfg/cfg.h"
#include "src/bvh.h"
#include "src/contacts.h"
#include "src/conventions.h"
#include "src/rig.h"
#include "src/skeleton.h"
#include "src/status.h"

namespace bvhfit::render {

enum class UpAxis { kY, kZ };
enum class View { kFront, kSide, kTop, kThreeQuarter };

// "front", "side", "top", "three-quarter". Errors name the accepted values.
Status ParseView(const std::string& text, View* out);
const char* ViewName(View view);

// Which side of the body a joint is on; bones take the side of their child joint.
enum class Side : std::uint8_t { kCenter, kLeft, kRight };

// Sides from joint names ("Left*", "*_L", "lThigh", "LHipJoint", "hand.L", "UpperArmR", ...);
// a joint without a side token inherits its parent's. When no name carries a side, falls
// back to the rest position: the horizontal axis along which the rest pose is widest is
// lateral, +X (Y-up) or -X (Z-up, Torque's C flips x) being left.
std::vector<Side> ClassifySides(const Skeleton& skeleton, UpAxis up);
// The side a single name announces, kCenter when it names none.
Side SideFromName(const std::string& name);

// Colours, 0..1 sRGB. Exposed so tests can look for them in the decoded image.
struct Rgb {
  double r = 0, g = 0, b = 0;
};
constexpr Rgb kLeftColour{0.10, 0.40, 0.85};    // blue
constexpr Rgb kRightColour{0.85, 0.20, 0.12};   // red
constexpr Rgb kCenterColour{0.22, 0.22, 0.22};  // near black
constexpr Rgb kBackgroundColour{1.0, 1.0, 1.0};
// Dots under planted feet (PNG; a GIF shows them in the nearest palette ink).
constexpr Rgb kPlantedColour{0.10, 0.62, 0.25};

// One skeleton and its poses at the sheet's frames.
using bvhfit::SkinnedMesh;  // src/skinned_mesh.h (tools/render/mesh.h)

struct Track {
  std::string label;                 // row / panel caption, e.g. "source 01_01.bvh"
  // When set, the track is drawn as this skinned mesh (posed from world_from_joint, flat
  // shaded) instead of sticks, with the ground at `floor_height`, else the mesh's rest floor.
  std::shared_ptr<const SkinnedMesh> mesh;
  // Height along the track's up, track units, of the floor the output keeps the feet on
  // (`--floor source`'s, cfg/foot_ground.h). Not always the mesh's rest floor: a rig whose
  // bind pose floats a leg above its node pose (raylib's girl) stands on the ground below,
  // and a line at the rest floor drew her knee-deep under it. NaN: the rest floor.
  double floor_height = std::numeric_limits<double>::quiet_NaN();
  Skeleton skeleton;
  std::vector<bool> drawn;           // per joint; empty draws all (glTF: false for Armature)
  std::vector<Side> sides;           // per joint; empty: ClassifySides(skeleton, scene.up)
  Mat3 drawing_from_track_axes = Mat3::Identity();  // axis change into the drawing axes
  double scale = 1.0;                // drawing length units per track length unit
  // The joint whose horizontal motion RenderOptions::follow_root removes (the one carrying
  // the root motion: hips, not a static glTF root bone); -1: the first drawn joint.
  int follow_joint = -1;
  // world_from_joint (track axes and units) for every joint, one vector per sheet frame.
  std::vector<std::vector<Transform>> world_from_joint;
  // Per sheet frame, the joints of planted feet (src/contacts.h): a green dot on the
  // ground under each. Empty: none marked.
  std::vector<std::vector<int>> planted;
};

struct Scene {
  std::string title;
  std::vector<Track> tracks;                 // 1 or 2: source first, then target
  std::vector<std::int64_t> frame_numbers;   // clip frame shown in each sheet frame
  // Mean limb-direction error (degrees) of the last track per sheet frame; empty or NaN
  // entries write nothing. Written under the target's cells / panel.
  std::vector<double> error_deg;
  UpAxis up = UpAxis::kY;                    // of the drawing axes
  double gif_frame_time_s = 1.0 / 30.0;      // GIF delay per sheet frame
};

struct RenderOptions {
  int width_px = 0, height_px = 0;  // 0: a default for the format and row count
  View view = View::kFront;
  // Subtract each track's horizontal root position per frame (the grid moves instead), so a
  // walk stays in its cell. The same camera and scale still serve every cell and track.
  bool follow_root = true;
};

// Where things landed in the image, for tests and callers that annotate.
struct DrawnTrack {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;               // the row (PNG) or panel (GIF), px
  std::vector<std::vector<Eigen::Vector2d>> joint_px;  // [sheet frame][joint], image px, y down
};
struct DrawnGeometry {
  int width_px = 0, height_px = 0;
  std::vector<DrawnTrack> tracks;
};

// Checks the scene (matching sizes, finite poses, 1-2 tracks, at least one frame).
Status ValidateScene(const Scene& scene);

// The PNG contact sheet. `geometry` (optional) receives the projected joints.
Status RenderPngToBytes(const Scene& scene, const RenderOptions& options, std::string* png_bytes,
                        DrawnGeometry* geometry = nullptr);
// The looping GIF, one GIF frame per sheet frame, delay scene.gif_frame_time_s.
Status RenderGifToBytes(const Scene& scene, const RenderOptions& options, std::string* gif_bytes,
                        DrawnGeometry* geometry = nullptr);
// By extension (.png or .gif), written atomically.
Status RenderToFile(const Scene& scene, const RenderOptions& options, const std::string& path,
                    DrawnGeometry* geometry = nullptr);

// ---- Pictures from motion files ------------------------------------------------------

// `A:B:STEP`, Python-like: frames A, A+STEP, ... < B. Any part may be empty ("::10",
// "100:", "5:50"); B may be negative (from the end). Without STEP the renderer picks it.
struct FrameSelection {
  std::int64_t first = 0;
  std::int64_t end = INT64_MAX;  // exclusive; negative counts from the clip's end
  std::int64_t step = 0;         // 0: automatic (PNG: ~8 frames across; GIF: ~25 fps)
};
Status ParseFrameSelection(const std::string& text, FrameSelection* out);
// The clip frames a selection picks. `png` picks the automatic step for a sheet, else for
// an animation at `frame_time_s`. Errors when nothing is left.
Status ResolveFrames(const FrameSelection& selection, std::int64_t num_frames, double frame_time_s, bool png,
                     std::vector<std::int64_t>* frames);

// Up axis of a posed skeleton from its extents: Z when it is taller along Z than along Y.
UpAxis DetectUpAxis(const std::vector<Vec3>& world_positions);
// Joint and End Site positions of a pose (world_from_joint per joint).
std::vector<Vec3> PosePoints(const Skeleton& skeleton, const std::vector<Transform>& world_from_joint);
// The rotation from `from` axes to `to` axes of a BVH track: identity, YUpFromZUp (Z to Y)
// or its inverse (Y to Z), the turns bvhfit reads and writes Z-up BVH with.
Mat3 AxesFromTo(UpAxis from, UpAxis to);
// Extent along `up` of a set of points (0 when empty).
double HeightAlong(const std::vector<Vec3>& points, UpAxis up);

struct PictureOptions {
  FrameSelection frames;
  RenderOptions render;
  std::string source_name;  // captions; empty: "source" / the rig's file name
  std::string target_name;
  std::string cfg_name;     // also names the cfg in validation messages
  // Drawing axes (the target's). kAuto: glTF Y-up, else the up the rig's rest pose shows;
  // for a retargeted BVH or a source alone, the up of its first frame.
  enum class TargetUp { kAuto, kY, kZ } target_up = TargetUp::kAuto;
  bool gif = false;                    // picks frames for an animation
  bool mesh = false;                   // draw the target's skinned mesh (glTF rigs)
  double gif_fps = 0.0;                // > 0 overrides the clip's rate (GIF delay)
  // The pairs (with roles) the per-cell number measures (cfg/bone_measure.h); empty: the
  // cfg's lines without roles (segments only, no body frames).
  std::vector<MeasuredPair> measure_pairs;
  // The source's foot contacts (tools/app/app_feet.h FindSourceContacts): planted feet
  // are marked on the source track. nullptr: not marked.
  const SourceContacts* contacts = nullptr;
};

// Source + target with the cfg applied (ApplyFrame, with every hook of `apply`: give it the
// output's motion, OutputMotion below), the per-frame mean of the bone measure
// (cfg/bone_measure.h, source reference = its zero pose) as the error row.
Status BuildRetargetScene(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& apply,
                          const PictureOptions& options, Scene* out);
// The source alone (one row).
Status BuildSourceScene(const RawBvh& source, const PictureOptions& options, Scene* out);
// Source + a retargeted BVH (drawn in the output's axes, scaled to the output's height).
Status BuildOutputScene(const RawBvh& source, const RawBvh& output, const PictureOptions& options, Scene* out);

// The contact sheet `retarget --picture` and `check --picture` write: validates the cfg,
// applies it and writes a PNG atomically (8 frames across the clip, front view).
Status WriteRetargetPicture(const std::string& png_path, const RawBvh& source, const Rig& target, const Cfg& cfg,
                            const ApplyOptions& options, const PictureOptions& picture = PictureOptions());

// ---- `--picture OUT.png` of `retarget` and `check` ----------------------------------

// Refuses a picture path that is not .png/.gif or names an input (call before any work).
Status CheckPicturePath(const std::string& picture_path, const std::vector<std::string>& inputs);

// The C and scale a cfg's numbers assume: those its bvhfit comment records (MakeCfgComment;
// C only when it is a proper rotation), else `fallback_axes` and the leg-length ratio of
// the two rest skeletons (src/rig_measure.h, what `--scale auto` uses).
ApplyOptions PictureApplyOptions(const Cfg& cfg, const RawBvh& source, const Rig& target, const Mat3& fallback_axes);

// What makes the output's motion once C and scale are chosen (apply->root_offset, grounding,
// after_frame: `--floor`, `--feet`, `--stride`, `--root-motion`), so that a picture draws the
// motion the output has. tools/app's PictureMotion gives the one choice apply and retarget
// make (ChooseFloorAndFeet), which this layer cannot call. Empty: the plain scaled root.
using OutputMotion = std::function<Status(const RawBvh& source, const Rig& target, const Cfg& cfg, ApplyOptions* apply)>;

// The pairs, with the mapping's roles, the per-cell number measures for a cfg (hips and chest
// by their body frame): tools/app's PictureMeasurePairs, which maps, as the summary does.
// Empty: the cfg's lines without roles, which judges branching nodes by one child segment
// and so disagrees with the summary.
using MeasurePairsOf = std::function<std::vector<MeasuredPair>(const Skeleton& source, const Skeleton& target,
                                                               const Cfg& cfg)>;

// WriteRetargetPicture on files: loads SOURCE.bvh, the rig and the cfg, takes C and scale
// from PictureApplyOptions (fallback C: the rig's guessed up, as `--target-up auto`), then
// the output's motion.
Status WriteRetargetPictureFromFiles(const std::string& picture_path, const std::string& source_path,
                                     const std::string& rig_path, const RigLoadOptions& rig_options,
                                     const std::string& cfg_path, bool classic,
                                     const std::string& source_up = "auto", const OutputMotion& motion = OutputMotion(),
                                     const MeasurePairsOf& pairs_of = MeasurePairsOf());

// The same for a command that holds the loaded inputs and chose C itself (`check`): parses
// the cfg text strictly, uses `target_from_source_axes`, the scale as PictureApplyOptions.
Status WriteRetargetPictureFromCfgText(const std::string& picture_path, const RawBvh& source, const Rig& target,
                                       const std::string& cfg_text, const std::string& cfg_path,
                                       const Mat3& target_from_source_axes, bool classic,
                                       const std::string& source_name, const OutputMotion& motion = OutputMotion(),
                                       const MeasurePairsOf& pairs_of = MeasurePairsOf());

}  // namespace bvhfit::render
