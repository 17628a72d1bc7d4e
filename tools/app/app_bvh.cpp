#include "tools/app/app_bvh.h"

#include <cstdio>
#include <filesystem>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "src/io.h"
#include "tools/app/app.h"

namespace bvhfit::app {
namespace {

namespace fs = std::filesystem;
// ordered_json keeps keys in the order the issue documents ("format" first).
using json = nlohmann::ordered_json;

json Vec3Json(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

// Joint names are bytes from the file: invalid UTF-8 (e.g. Latin-1) becomes U+FFFD in JSON
// instead of making dump() throw.
std::string DumpJson(const json& j) { return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace); }

// A name for the terminal: control bytes and non-ASCII escaped.
std::string Shown(const std::string& name) { return PrintableForMessage(name, 1000); }

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool IsBvhPath(const std::string& path) { return Lower(fs::path(path).extension().string()) == ".bvh"; }

std::string PositionModeText(const RawBvh& bvh) {
  bool any = false;
  for (const BvhJoint& joint : bvh.joints) {
    if (joint.parent == kNoParent) continue;
    for (BvhChannel c : joint.channels) any |= c <= BvhChannel::kZposition;
  }
  if (!any) return fmt::format("{} (no non-root position channels; the mode changes nothing)",
                               PositionModeName(bvh.position_mode));
  return fmt::format("{} ({})", PositionModeName(bvh.position_mode),
                     bvh.position_mode_detected ? "detected from the data" : "forced by --position-mode");
}

int InfoBvh(const InfoArgs& args) {
  RawBvh bvh;
  BvhReadOptions options;
  options.position_mode = args.position_mode;
  options.max_stored_frames = 1000;  // info validates every line but prints only a summary
  if (Status s = ReadBvhFile(args.path, options, &bvh); !s) return ReportError(s);
  for (const std::string& w : bvh.warnings) std::fprintf(stderr, "bvhfit: warning: %s\n", w.c_str());
  const std::vector<Vec3> rest_world = RestWorldPositions(BvhSkeleton(bvh));
  const UpAxisGuess up = GuessBvhUpAxis(bvh);
  const double duration_s = static_cast<double>(bvh.num_frames) * bvh.frame_time_s;
  if (args.json) {
    json joints = json::array();
    for (int i = 0; i < bvh.num_joints(); ++i) {
      const BvhJoint& joint = bvh.joints[i];
      json channels = json::array();
      for (BvhChannel c : joint.channels) channels.push_back(ChannelName(c));
      json end_sites = json::array();
      for (const Vec3& e : joint.end_sites) end_sites.push_back(Vec3Json(e));
      joints.push_back({{"index", i},
                        {"name", joint.name},
                        {"parent", joint.parent},
                        {"offset", Vec3Json(joint.offset)},
                        {"channels", channels},
                        {"end_sites", end_sites},
                        {"rest_world_position", Vec3Json(rest_world[i])}});
    }
    json warnings = json::array();
    for (const std::string& w : bvh.warnings) warnings.push_back(w);
    const json out = {{"format", "bvh"},
                      {"joints", joints},
                      {"frames", bvh.num_frames},
                      {"frame_time", bvh.frame_time_s},
                      {"declared_frames", bvh.declared_frames},
                      {"duration", duration_s},
                      {"up_axis", up.Name()},
                      {"position_mode", PositionModeName(bvh.position_mode)},
                      {"position_mode_detected", bvh.position_mode_detected},
                      {"warnings", warnings}};
    std::printf("%s\n", DumpJson(out).c_str());
    return kExitOk;
  }
  int end_sites = 0;
  for (const BvhJoint& joint : bvh.joints) end_sites += static_cast<int>(joint.end_sites.size());
  std::string text = fmt::format("{}: BVH, {} joints, {} End Sites, {} channels per frame\n", args.path,
                                 bvh.num_joints(), end_sites, bvh.num_columns);
  text += "index parent name offset channels\n";
  for (int i = 0; i < bvh.num_joints(); ++i) {
    const BvhJoint& joint = bvh.joints[i];
    std::string channels;
    for (BvhChannel c : joint.channels) channels += std::string(" ") + ChannelName(c);
    text += fmt::format("{:5} {:6} {} offset({:g}, {:g}, {:g}) channels {}{}\n", i, joint.parent, Shown(joint.name),
                        joint.offset.x(), joint.offset.y(), joint.offset.z(), joint.channels.size(), channels);
  }
  text += fmt::format("frames: {}\n", bvh.num_frames);
  text += fmt::format("frame time: {:g} s ({:.4g} fps)\n", bvh.frame_time_s, 1.0 / bvh.frame_time_s);
  text += fmt::format("duration: {:.4f} s (frames x frame time)\n", duration_s);
  text += fmt::format("up axis (guess): {} ({})\n", up.Name(), up.reason);
  text += fmt::format("position mode: {}\n", PositionModeText(bvh));
  std::fputs(text.c_str(), stdout);
  return kExitOk;
}

int InfoRig(const InfoArgs& args) {
  Rig rig;
  if (Status s = LoadRig(args.path, args.rig, &rig); !s) return ReportError(s);
  const Skeleton& sk = rig.skeleton;
  const std::vector<Transform> world = RestWorld(sk);
  if (args.json) {
    json joints = json::array();
    for (int i = 0; i < sk.size(); ++i) {
      const Transform& local = sk.rest_local[i];
      json node = {{"index", i},
                   {"name", sk.names[i]},
                   {"parent", sk.parents[i]},
                   {"offset", Vec3Json(local.translation)},
                   // Local rest rotation (parent_from_joint), stored x,y,z,w as in glTF.
                   {"rest_rotation", json::array({local.rotation.x(), local.rotation.y(), local.rotation.z(),
                                                  local.rotation.w()})},
                   {"rest_world_position", Vec3Json(world[i].translation)}};
      if (i < static_cast<int>(rig.is_skin_joint.size())) node["skin_joint"] = static_cast<bool>(rig.is_skin_joint[i]);
      if (i < static_cast<int>(rig.gltf_node.size())) node["gltf_node"] = rig.gltf_node[i];
      joints.push_back(node);
    }
    json out = {{"format", rig.format}, {"joints", joints}, {"skin", rig.skin}};
    if (!rig.skins.empty()) out["skins"] = rig.skins;  // what --skin N picks from (Assimp rigs)
    std::printf("%s\n", DumpJson(out).c_str());
    return kExitOk;
  }
  std::string text = fmt::format("{}: {}, {} nodes{}\n", args.path, rig.format, sk.size(),
                                 rig.skin >= 0 ? fmt::format(", skin {}", rig.skin) : "");
  for (const std::string& line : rig.skins) text += line + (rig.skins.size() > 1 ? " (--skin N)\n" : "\n");
  text += "index parent name rest_world_position rest_rotation(x,y,z,w)\n";
  for (int i = 0; i < sk.size(); ++i) {
    const Vec3& p = world[i].translation;
    const Quat& q = sk.rest_local[i].rotation;
    const bool helper = i < static_cast<int>(rig.is_skin_joint.size()) && !rig.is_skin_joint[i];
    text += fmt::format("{:5} {:6} {} world({:.5g}, {:.5g}, {:.5g}) rot({:.4f}, {:.4f}, {:.4f}, {:.4f}){}\n", i,
                        sk.parents[i], Shown(sk.names[i]), p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w(),
                        helper ? " (not a skin joint)" : "");
  }
  std::fputs(text.c_str(), stdout);
  return kExitOk;
}

std::uintmax_t FileSize(const std::string& path) {
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(path, ec);
  return ec ? 0 : size;
}

// Writes `bvh` to `path` through AtomicFile; *bytes gets the size written.
Status WriteBvhFile(const RawBvh& bvh, const BvhWriteOptions& options, const std::string& path, long* bytes) {
  AtomicFile file;
  if (Status s = file.Open(path); !s) return s;
  if (Status s = WriteBvh(bvh, options, file.stream()); !s) return Status::Error(fmt::format("{}: {}", path, s.message()));
  *bytes = std::ftell(file.stream());
  return file.Commit();
}

}  // namespace

bool ParsePositionMode(const std::string& text, PositionMode* mode) {
  if (text == "auto") *mode = PositionMode::kAuto;
  else if (text == "add") *mode = PositionMode::kAdd;
  else if (text == "replace") *mode = PositionMode::kReplace;
  else return false;
  return true;
}

std::string DerivedOutputPath(const std::string& input, const std::string& suffix) {
  fs::path p(input);
  const std::string ext = p.extension().string();
  p.replace_extension();
  return p.string() + "." + suffix + (ext.empty() ? ".bvh" : ext);
}

int RunInfo(const InfoArgs& args) {
  if (Status s = CheckInputFile(args.path); !s) return ReportError(s);
  return IsBvhPath(args.path) ? InfoBvh(args) : InfoRig(args);
}

int RunClean(const CleanArgs& args) {
  const std::string output = args.output.empty() ? DerivedOutputPath(args.input, "new") : args.output;
  if (Status s = CheckOutputNotInput(output, {args.input}); !s) return ReportError(s);
  RawBvh in;
  BvhReadOptions read;
  read.position_mode = args.position_mode;
  if (Status s = ReadBvhFile(args.input, read, &in); !s) return ReportError(s);
  for (const std::string& w : in.warnings) std::fprintf(stderr, "bvhfit: warning: %s\n", w.c_str());
  RawBvh cleaned;
  BvhCleanReport report;
  if (Status s = CleanBvh(in, args.clean, &cleaned, &report); !s) return ReportError(s);
  BvhWriteOptions write;
  write.decimals = args.clean.decimals;
  long bytes_after = 0;
  if (Status s = WriteBvhFile(cleaned, write, output, &bytes_after); !s) return ReportError(s);
  const std::uintmax_t bytes_before = FileSize(args.input);
  std::string text = fmt::format("{} -> {}\n", args.input, output);
  text += fmt::format("bytes: {} -> {} ({:.1f}%)\n", bytes_before, bytes_after,
                      bytes_before ? 100.0 * static_cast<double>(bytes_after) / static_cast<double>(bytes_before) : 0.0);
  for (const std::string& change : report.changes) text += "  " + change + "\n";
  std::fputs(text.c_str(), stdout);
  return kExitOk;
}

int RunCrop(const CropArgs& args) {
  const std::string output = args.output.empty() ? DerivedOutputPath(args.input, "crop") : args.output;
  if (Status s = CheckOutputNotInput(output, {args.input}); !s) return ReportError(s);
  RawBvh in;
  if (Status s = ReadBvhFile(args.input, BvhReadOptions(), &in); !s) return ReportError(s);
  for (const std::string& w : in.warnings) std::fprintf(stderr, "bvhfit: warning: %s\n", w.c_str());
  std::int64_t first = 0, last = 0;
  if (Status s = ParseFrameRange(args.frames, in.num_frames, &first, &last); !s) return ReportError(s);
  RawBvh cropped;
  if (Status s = CropBvh(in, first, last, &cropped); !s) return ReportError(s);
  BvhWriteOptions write;
  write.decimals = args.decimals;
  long bytes = 0;
  if (Status s = WriteBvhFile(cropped, write, output, &bytes); !s) return ReportError(s);
  std::printf("%s -> %s: frames %lld..%lld (%lld of %lld), %ld bytes\n", args.input.c_str(), output.c_str(),
              static_cast<long long>(first), static_cast<long long>(last), static_cast<long long>(cropped.num_frames),
              static_cast<long long>(in.num_frames), bytes);
  return kExitOk;
}

}  // namespace bvhfit::app
