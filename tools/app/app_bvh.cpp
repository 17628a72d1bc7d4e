#include "tools/app/app_bvh.h"

#include <cstdio>
#include <filesystem>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "src/bvh_axes.h"
#include "src/contacts.h"
#include "src/io.h"
#include "src/torque_names.h"
#include "tools/app/app.h"
#include "tools/app/app_feet.h"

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

// The contacts of the whole motion for `info --contacts`.
Status InfoContacts(const InfoArgs& args, SourceContacts* out) {
  RawBvh whole;
  BvhReadOptions options;
  options.position_mode = args.position_mode;
  if (Status s = ReadBvhFile(args.path, options, &whole); !s) return s;
  if (Status s = ApplySourceUp("auto", &whole); !s) return s;
  if (Status s = FindSourceContacts(whole, FindSourceLegs(whole), out); !s) {
    return Status::Error(fmt::format("{}: {}", args.path, s.message()));
  }
  return Status::Ok();
}

json ContactsJson(const SourceContacts& c) {
  json feet = json::array();
  auto intervals = [](const std::vector<ContactInterval>& v) {
    json a = json::array();
    for (const ContactInterval& i : v) a.push_back(json::array({i.first, i.last}));
    return a;
  };
  for (const FootContacts& f : c.feet) {
    feet.push_back({{"name", f.name},
                    {"ankle_joint", f.foot.ankle.joint},
                    {"toe_joint", f.foot.toe.joint >= 0 ? json(f.foot.toe.joint) : json(nullptr)},
                    {"ankle", intervals(f.ankle)},
                    {"toe", f.foot.toe.joint >= 0 ? intervals(f.toe) : json(nullptr)}});
  }
  return {{"floor_height", c.floor_height},
          {"leg_length", c.leg_length},
          {"height_leg_lengths", c.thresholds.height_leg_lengths},
          {"speed_leg_lengths_per_s", c.thresholds.speed_leg_lengths_per_s},
          {"release_factor", c.thresholds.release_factor},
          {"min_duration_s", c.thresholds.min_duration_s},
          {"feet", feet}};
}

int InfoBvh(const InfoArgs& args) {
  SourceContacts contacts;
  if (args.contacts) {
    if (Status s = InfoContacts(args, &contacts); !s) return ReportError(s);
  }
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
    json with_contacts = out;
    if (args.contacts) with_contacts["contacts"] = ContactsJson(contacts);
    std::printf("%s\n", DumpJson(with_contacts).c_str());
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
  if (args.contacts) text += FormatContacts(contacts);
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

// `info --torque-names`: the node list of the shape Torque builds from the file, with
// the names a DSQ for it must use (src/torque_names.h has the rules).
int InfoTorqueNames(const InfoArgs& args) {
  Rig rig;
  if (Status s = LoadRig(args.path, args.rig, &rig); !s) return ReportError(s);
  TorqueShape shape;
  if (Status s = TorqueShapeOfRig(rig, &shape); !s) return ReportError(s);
  int rig_nodes_in_shape = 0;
  for (const TorqueShapeNode& n : shape.nodes) rig_nodes_in_shape += n.rig_node >= 0 ? 1 : 0;
  if (args.json) {
    json nodes = json::array();
    for (size_t i = 0; i < shape.nodes.size(); ++i) {
      const TorqueShapeNode& n = shape.nodes[i];
      nodes.push_back({{"index", i},
                       {"name", n.name},
                       {"assimp_name", n.assimp_name},
                       {"parent", n.parent},
                       // The cfg index of the node (the rig's order), null for shape nodes the rig does not hold.
                       {"rig_index", n.rig_node >= 0 ? json(n.rig_node) : json(nullptr)}});
    }
    json rig_names = json::array();
    for (int r = 0; r < rig.skeleton.size(); ++r) {
      const int t = shape.node_of_rig[r];
      rig_names.push_back({{"rig_index", r},
                           {"name", rig.skeleton.names[r]},
                           {"torque_index", t >= 0 ? json(t) : json(nullptr)},
                           {"torque_name", t >= 0 ? json(shape.nodes[t].name) : json(nullptr)}});
    }
    const json out = {{"format", rig.format}, {"torque_nodes", nodes}, {"rig_nodes", rig_names}};
    std::printf("%s\n", DumpJson(out).c_str());
    return kExitOk;
  }
  std::string text = fmt::format(
      "{}: Torque's shape of this file (Torque3D's assimp loader): {} nodes, {} of them the rig's {} nodes\n",
      args.path, shape.nodes.size(), rig_nodes_in_shape, rig.skeleton.size());
  text += "torque_index parent torque_name (assimp_name) rig_index\n";
  for (size_t i = 0; i < shape.nodes.size(); ++i) {
    const TorqueShapeNode& n = shape.nodes[i];
    const std::string renamed = n.assimp_name != n.name ? fmt::format(" (assimp: '{}')", Shown(n.assimp_name)) : "";
    const std::string rig_part = n.rig_node >= 0 ? fmt::format("rig {}", n.rig_node) : "not a rig node";
    text += fmt::format("{:5} {:6} {}{} {}\n", i, n.parent, Shown(n.name), renamed, rig_part);
  }
  for (int r = 0; r < rig.skeleton.size(); ++r) {
    if (shape.node_of_rig[r] < 0) {
      text += fmt::format("rig node {} '{}' is not in Torque's shape (outside the scene assimp loads): a DSQ cannot "
                          "animate it\n", r, Shown(rig.skeleton.names[r]));
    }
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
  if (args.contacts && !IsBvhPath(args.path)) {
    return ReportError(Status::Error(fmt::format("{}: --contacts lists the foot contacts of a motion; expected a .bvh",
                                                 args.path)));
  }
  if (Status s = CheckInputFile(args.path); !s) return ReportError(s);
  if (args.torque_names) return InfoTorqueNames(args);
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
