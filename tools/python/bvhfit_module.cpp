// The Python module `bvhfit`: include/bvhfit/bvhfit.h for scripts.
//
//   src = bvhfit.load_bvh(p); rig = bvhfit.load_rig(p); m = bvhfit.map(src, rig)
//   cfg = bvhfit.solve(src, rig, m); frames = bvhfit.apply(src, rig, cfg)
//
// Arrays are numpy arrays filled in C++ (ApplyFrames writes straight into them, with the
// GIL released), so applying a clip does no Python work per frame. Reports are dicts
// (json.loads of the very text the CLI writes). Every error is a `bvhfit.Error` carrying the
// CLI's message and, when the message is about a file, `file`, `line`, `column`;
// `bvhfit.ParseError` (a subclass) when it has a line.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>
#include <utility>
#include <vector>

#include "bvhfit/bvhfit.h"

namespace py = pybind11;
namespace api = bvhfit::api;

namespace {

PyObject* g_error = nullptr;        // bvhfit.Error
PyObject* g_parse_error = nullptr;  // bvhfit.ParseError(Error)

// Raises the status as bvhfit.Error / ParseError with the message and its location.
void Raise(const api::Status& s, py::object report = py::none()) {
  PyObject* type = s.line > 0 ? g_parse_error : g_error;
  py::object error = py::reinterpret_borrow<py::object>(type)(s.message);
  error.attr("message") = s.message;
  error.attr("file") = s.file.empty() ? py::object(py::none()) : py::object(py::str(s.file));
  error.attr("line") = s.line;
  error.attr("column") = s.column;
  error.attr("report") = report;
  PyErr_SetObject(type, error.ptr());
  throw py::error_already_set();
}

void Throw(const api::Status& s) {
  if (!s) Raise(s);
}

py::object JsonLoads(const std::string& text) {
  return py::module_::import("json").attr("loads")(py::str(text));
}

// What `solve` made, carried on the Cfg object so `cfg.report` works.
struct PyCfg {
  api::Cfg cfg;
  bool solved = false;
  api::Solution solution;  // when solved (solution.cfg == cfg at solve time)
};

api::ApplyOptions ApplyOptionsOf(const py::object& target_up, const py::object& scale, const std::string& floor,
                                 bool classic, const std::string& feet, const std::string& root_motion,
                                 const std::string& stride) {
  api::ApplyOptions o;
  if (!target_up.is_none()) o.target_up = py::str(target_up).cast<std::string>();
  if (!scale.is_none()) o.scale = py::str(scale).cast<std::string>();
  o.floor = floor;
  o.classic = classic;
  o.feet = feet;
  o.root_motion = root_motion;
  o.stride = stride;
  return o;
}

py::dict PairDict(const api::BonePair& p) {
  py::dict d;
  d["source"] = p.source;
  d["source_name"] = p.source_name;
  d["target"] = p.target;
  d["target_name"] = p.target_name;
  d["role"] = p.role;
  d["confidence"] = p.confidence;
  d["reason"] = p.reason;
  return d;
}

api::ApplyPlan Prepare(const api::Source& source, const api::Rig& rig, const PyCfg& cfg, const py::object& target_up,
                       const py::object& scale, const std::string& floor, bool classic, const std::string& feet,
                       const std::string& root_motion, const std::string& stride) {
  api::ApplyPlan plan;
  Throw(api::PrepareApply(source, rig, cfg.cfg,
                          ApplyOptionsOf(target_up, scale, floor, classic, feet, root_motion, stride), &plan));
  return plan;
}

// Frames [first, first + count) of a prepared apply: numpy arrays filled by ApplyFrames
// without the GIL.
py::dict ApplyPlanFrames(const api::ApplyPlan& plan, std::int64_t first, std::int64_t count) {
  if (count < 0) count = plan.num_frames() - first;
  const py::ssize_t frames = count > 0 ? static_cast<py::ssize_t>(count) : 0;
  const py::ssize_t nodes = plan.num_nodes();
  py::array_t<double> rotations({frames, nodes, py::ssize_t{4}});
  py::array_t<double> translations({frames, nodes, py::ssize_t{3}});
  double* r = rotations.mutable_data();
  double* t = translations.mutable_data();
  api::Status status;
  {
    py::gil_scoped_release release;
    status = api::ApplyFrames(plan, first, count, r, t);
  }
  Throw(status);
  const int root = plan.translation_node();
  py::object root_translation = py::none();
  if (root >= 0) {
    py::array_t<double> rt_array({frames, py::ssize_t{3}});
    auto rt = rt_array.mutable_unchecked<2>();
    auto tr = translations.unchecked<3>();
    for (py::ssize_t f = 0; f < frames; ++f) {
      for (py::ssize_t a = 0; a < 3; ++a) rt(f, a) = tr(f, root, a);
    }
    root_translation = rt_array;
  }
  py::dict out;
  out["rotations"] = rotations;          // (frames, nodes, 4) local x, y, z, w
  out["translations"] = translations;    // (frames, nodes, 3) local, target units
  out["root_translation"] = root_translation;  // (frames, 3), None when no node takes it
  out["translation_node"] = root;
  out["first_frame"] = first;
  out["frame_time_s"] = plan.frame_time_s();
  out["scale"] = plan.scale();
  out["notes"] = plan.notes();
  return out;
}

using CArray = py::array_t<double, py::array::c_style>;

// `object` as a writable C-contiguous float64 array of shape (frames, nodes, width)
// without a copy (a copy would be filled instead of the caller's array).
CArray OutputArray(const py::object& object, const api::ApplyPlan& plan, py::ssize_t width, const char* name) {
  const std::string expected = std::string(name) + ": expected a writable C-contiguous float64 numpy array of shape " +
                               "(frames, " + std::to_string(plan.num_nodes()) + ", " + std::to_string(width) + ")";
  if (!py::isinstance<CArray>(object)) Raise(api::Status{expected, "", 0, 0});
  CArray a = py::reinterpret_borrow<CArray>(object);
  if (!a.writeable() || a.ndim() != 3 || a.shape(1) != plan.num_nodes() || a.shape(2) != width) {
    Raise(api::Status{expected, "", 0, 0});
  }
  return a;
}

// Into caller-owned arrays (reused across calls, as an engine fills its buffers):
// rotations (n, nodes, 4) and translations (n, nodes, 3) or None, n frames from `first`.
void ApplyPlanInto(const api::ApplyPlan& plan, std::int64_t first, const py::object& rotations_obj,
                   const py::object& translations_obj) {
  CArray rotations = OutputArray(rotations_obj, plan, 4, "rotations");
  double* t = nullptr;
  CArray translations;
  if (!translations_obj.is_none()) {
    translations = OutputArray(translations_obj, plan, 3, "translations");
    if (translations.shape(0) != rotations.shape(0)) {
      Raise(api::Status{"translations: expected as many frames as rotations", "", 0, 0});
    }
    t = translations.mutable_data();
  }
  double* r = rotations.mutable_data();
  const std::int64_t count = rotations.shape(0);
  api::Status status;
  {
    py::gil_scoped_release release;
    status = api::ApplyFrames(plan, first, count, r, t);
  }
  Throw(status);
}

// bvhfit.Error and its subclass bvhfit.ParseError (an error at a line of a file).
void BindErrors(py::module_& m) {
  g_error = PyErr_NewExceptionWithDoc("bvhfit.Error",
                                      "A bvhfit error: the message the CLI prints; file, line, column when known.",
                                      PyExc_Exception, nullptr);
  g_parse_error = PyErr_NewExceptionWithDoc("bvhfit.ParseError", "A bvhfit error at a line (and column) of a file.",
                                            g_error, nullptr);
  m.attr("Error") = py::reinterpret_borrow<py::object>(g_error);
  m.attr("ParseError") = py::reinterpret_borrow<py::object>(g_parse_error);
}

// Source and Rig, and the loaders that make them.
void BindInputs(py::module_& m) {
  py::class_<api::Source>(m, "Source", "A source motion (BVH or CMU AMC), turned Y-up")
      .def_property_readonly("path", &api::Source::path)
      .def_property_readonly("joint_names", &api::Source::joint_names)
      .def_property_readonly("joint_parents", &api::Source::joint_parents)
      .def_property_readonly("num_frames", &api::Source::num_frames)
      .def_property_readonly("frame_time_s", &api::Source::frame_time_s)
      .def_property_readonly("source_up_note", &api::Source::source_up_note)
      .def_property_readonly("warnings", &api::Source::warnings)
      .def("__repr__", [](const api::Source& s) {
        return "<bvhfit.Source " + s.path() + ": " + std::to_string(s.num_joints()) + " joints, " +
               std::to_string(s.num_frames()) + " frames>";
      });

  py::class_<api::Rig>(m, "Rig", "A target rig (BVH, glTF/GLB/VRM, ...)")
      .def_property_readonly("path", &api::Rig::path)
      .def_property_readonly("format", &api::Rig::format)
      .def_property_readonly("node_names", &api::Rig::node_names)
      .def_property_readonly("node_parents", &api::Rig::node_parents)
      .def_property_readonly("warnings", &api::Rig::warnings)
      .def("__repr__", [](const api::Rig& r) {
        return "<bvhfit.Rig " + r.path() + ": " + r.format() + ", " + std::to_string(r.num_nodes()) + " nodes>";
      });

  m.def(
      "load_bvh",
      [](const std::string& path, const std::string& source_up, const std::string& asf) {
        api::SourceOptions o;
        o.source_up = source_up;
        o.asf = asf;
        api::Source s;
        Throw(api::LoadSource(path, o, &s));
        return s;
      },
      py::arg("path"), py::arg("source_up") = "auto", py::arg("asf") = "",
      "a source motion: .bvh, or CMU .amc (its .asf beside it or `asf`); turned Y-up per source_up");
  m.attr("load_source") = m.attr("load_bvh");
  m.def(
      "load_rig",
      [](const std::string& path, const std::string& rest, int skin) {
        api::RigOptions o;
        o.rest = rest;
        o.skin = skin;
        api::Rig r;
        Throw(api::LoadRig(path, o, &r));
        return r;
      },
      py::arg("path"), py::arg("rest") = "bind", py::arg("skin") = -1, "a target rig, any format the CLI reads");
}

// Mapping and map().
void BindMapping(py::module_& m) {
  py::class_<api::Mapping>(m, "Mapping", "Which source joint drives which target node")
      .def_property_readonly("pairs",
                             [](const api::Mapping& map) {
                               py::list l;
                               for (const api::BonePair& p : map.pairs) l.append(PairDict(p));
                               return l;
                             })
      .def_readonly("unmapped_source", &api::Mapping::unmapped_source)
      .def_readonly("unmapped_target", &api::Mapping::unmapped_target)
      .def_readonly("warnings", &api::Mapping::warnings)
      .def_readonly("source_is_humanoid", &api::Mapping::source_is_humanoid)
      .def_readonly("target_is_humanoid", &api::Mapping::target_is_humanoid)
      .def("to_dict", [](const api::Mapping& map) { return JsonLoads(map.json); },
           "the mapping as `bvhfit map --json` prints it");

  m.def(
      "map",
      [](const api::Source& source, const api::Rig& rig, const py::object& overrides, const std::string& map_file) {
        api::MapOptions o;
        o.overrides_file = map_file;
        if (!overrides.is_none()) {
          if (py::isinstance<py::dict>(overrides)) {
            for (auto item : py::reinterpret_borrow<py::dict>(overrides)) {
              o.overrides.emplace_back(py::str(item.first), py::str(item.second));
            }
          } else {
            o.overrides = overrides.cast<std::vector<std::pair<std::string, std::string>>>();
          }
        }
        api::Mapping mapping;
        Throw(api::Map(source, rig, o, &mapping));
        return mapping;
      },
      py::arg("source"), py::arg("rig"), py::arg("overrides") = py::none(), py::arg("map_file") = "",
      "maps source joints to target nodes; overrides: {source_name: target_name} or pairs");
}

// Cfg, and reading one: read_cfg(), parse_cfg().
void BindCfg(py::module_& m) {
  py::class_<PyCfg>(m, "Cfg", "A classic Torque retarget cfg (from solve, read_cfg or parse_cfg)")
      .def_property_readonly("comment", [](const PyCfg& c) { return c.cfg.comment; })
      .def_property_readonly("lines",
                             [](const PyCfg& c) {
                               py::list l;
                               for (const api::CfgLine& x : c.cfg.lines) {
                                 auto e = [](const api::EulerDeg& d) { return py::make_tuple(d.x, d.y, d.z); };
                                 py::dict d;
                                 d["source"] = x.source;
                                 d["target"] = x.target;
                                 d["pose_a"] = e(x.pose_a);
                                 d["pose_b"] = e(x.pose_b);
                                 d["fix_a"] = e(x.fix_a);
                                 d["fix_b"] = e(x.fix_b);
                                 d["line_number"] = x.line_number;
                                 l.append(d);
                               }
                               return l;
                             })
      .def_property_readonly("text", [](const PyCfg& c) { return api::CfgText(c.cfg); },
                             "exactly what `bvhfit solve -o OUT.cfg` writes")
      .def_property_readonly("report",
                             [](const PyCfg& c) {
                               return c.solved ? JsonLoads(c.solution.report_json) : py::object(py::none());
                             },
                             "the solve report (as `solve --report`), None for a cfg that was read")
      .def_property_readonly("summary", [](const PyCfg& c) { return c.solved ? c.solution.summary : std::string(); })
      .def_property_readonly("scale", [](const PyCfg& c) {
        return c.solved ? py::object(py::float_(c.solution.scale)) : py::object(py::none());
      })
      .def("write",
           [](const PyCfg& c, const std::string& path) { Throw(api::WriteCfgFile(path, c.cfg)); },
           py::arg("path"), "writes the cfg atomically (a .cfg path)")
      .def("__len__", [](const PyCfg& c) { return c.cfg.lines.size(); });

  m.def(
      "read_cfg",
      [](const std::string& path) {
        PyCfg c;
        Throw(api::ReadCfgFile(path, &c.cfg));
        return c;
      },
      py::arg("path"));
  m.def(
      "parse_cfg",
      [](const std::string& text, const std::string& name) {
        PyCfg c;
        Throw(api::ParseCfg(text, name, &c.cfg));
        return c;
      },
      py::arg("text"), py::arg("name") = "cfg");
}

// solve(): a Cfg that carries its report.
void BindSolve(py::module_& m) {
  m.def(
      "solve",
      [](const api::Source& source, const api::Rig& rig, const api::Mapping& mapping, const std::string& source_pose,
         const std::string& target_up, const py::object& scale) {
        api::SolveOptions o;
        o.source_pose = source_pose;
        o.target_up = target_up;
        o.scale = py::str(scale).cast<std::string>();
        PyCfg out;
        api::Status s;
        {
          py::gil_scoped_release release;
          s = api::Solve(source, rig, mapping, o, &out.solution);
        }
        Throw(s);
        out.cfg = out.solution.cfg;
        out.solved = true;
        return out;
      },
      py::arg("source"), py::arg("rig"), py::arg("mapping"), py::arg("source_pose") = "rest",
      py::arg("target_up") = "auto", py::arg("scale") = "auto", "fits the cfg (as `bvhfit solve`)");
}

// ApplyPlan, prepare_apply() and apply(): frames into numpy arrays.
void BindApply(py::module_& m) {
  py::class_<api::ApplyPlan>(m, "ApplyPlan", "A validated apply (C, scale, floor, feet and root motion chosen); frames on demand")
      .def_property_readonly("num_frames", &api::ApplyPlan::num_frames)
      .def_property_readonly("num_nodes", &api::ApplyPlan::num_nodes)
      .def_property_readonly("frame_time_s", &api::ApplyPlan::frame_time_s)
      .def_property_readonly("translation_node", &api::ApplyPlan::translation_node)
      .def_property_readonly("scale", &api::ApplyPlan::scale)
      .def_property_readonly("notes", &api::ApplyPlan::notes)
      .def("apply", &ApplyPlanFrames, py::arg("first") = 0, py::arg("count") = -1,
           "frames [first, first+count) as bvhfit.apply returns them")
      .def("apply_into", &ApplyPlanInto, py::arg("first"), py::arg("rotations"), py::arg("translations") = py::none(),
           "fills caller-owned float64 arrays (frames, nodes, 4) and (frames, nodes, 3) from frame `first`");
  m.def("prepare_apply", &Prepare, py::arg("source"), py::arg("rig"), py::arg("cfg"), py::arg("target_up") = py::none(),
        py::arg("scale") = py::none(), py::arg("floor") = "source", py::arg("classic") = false,
        py::arg("feet") = "", py::arg("root_motion") = "keep", py::arg("stride") = "",
        "validates the cfg and chooses C, scale, floor, feet, root motion and stride once (as `bvhfit apply`)");
  m.def(
      "apply",
      [](const api::Source& source, const api::Rig& rig, const PyCfg& cfg, const py::object& target_up,
         const py::object& scale, const std::string& floor, bool classic, const std::string& feet,
         const std::string& root_motion, const std::string& stride, std::int64_t first, std::int64_t count) {
        return ApplyPlanFrames(Prepare(source, rig, cfg, target_up, scale, floor, classic, feet, root_motion, stride),
                               first, count);
      },
      py::arg("source"), py::arg("rig"), py::arg("cfg"), py::arg("target_up") = py::none(),
        py::arg("scale") = py::none(), py::arg("floor") = "source", py::arg("classic") = false,
        py::arg("feet") = "", py::arg("root_motion") = "keep", py::arg("stride") = "", py::arg("first") = 0,
        py::arg("count") = -1,
        "the cfg applied to frames [first, first+count): dict of numpy arrays rotations (frames, nodes, 4; "
        "local x,y,z,w), translations (frames, nodes, 3), root_translation (frames, 3)");
}

// write(): an output file, as `bvhfit apply -o`.
void BindWrite(py::module_& m) {
  m.def(
      "write",
      [](const api::Source& source, const api::Rig& rig, const PyCfg& cfg, const std::string& path,
         const py::object& target_up, const py::object& scale, const std::string& floor, bool classic,
         const std::string& feet, const std::string& root_motion, const std::string& stride,
         const std::string& animation, bool dsq_cyclic,
         bool dsq_blend, const std::string& torque) {
        api::OutputOptions o;
        o.animation_name = animation;
        o.dsq_cyclic = dsq_cyclic;
        o.dsq_blend = dsq_blend;
        o.torque = torque;
        const api::ApplyOptions a = ApplyOptionsOf(target_up, scale, floor, classic, feet, root_motion, stride);
        api::Status s;
        {
          py::gil_scoped_release release;
          s = api::WriteOutput(source, rig, cfg.cfg, a, path, o);
        }
        Throw(s);
      },
      py::arg("source"), py::arg("rig"), py::arg("cfg"), py::arg("path"), py::arg("target_up") = py::none(),
      py::arg("scale") = py::none(), py::arg("floor") = "source", py::arg("classic") = false,
      py::arg("feet") = "", py::arg("root_motion") = "keep", py::arg("stride") = "", py::arg("animation") = "",
      py::arg("dsq_cyclic") = false, py::arg("dsq_blend") = false, py::arg("torque") = "t3d",
      "writes the retargeted motion (.bvh, .gltf, .glb, .dsq, .dae, .fbx) as `bvhfit apply -o`");
}

// check(): the report of `bvhfit check --json` as a dict.
void BindCheck(py::module_& m) {
  m.def(
      "check",
      [](const api::Source& source, const api::Rig& rig, const py::object& cfg, double threshold,
         const std::string& target_up, const std::string& source_pose, bool classic) {
        api::CheckOptions o;
        o.threshold_deg = threshold;
        o.target_up = target_up;
        o.source_pose = source_pose;
        o.classic = classic;
        api::CheckResult result;
        api::Status s;
        if (py::isinstance<PyCfg>(cfg)) {
          const PyCfg& c = cfg.cast<const PyCfg&>();
          s = api::Check(source, rig, api::CfgText(c.cfg), c.cfg.file_name.empty() ? "cfg" : c.cfg.file_name, o,
                         &result);
        } else {  // a path, read as `check --cfg` reads it (every bad line reported)
          s = api::CheckCfgFile(source, rig, py::str(cfg), o, &result);
        }
        py::object report = result.json.empty() ? py::object(py::none()) : JsonLoads(result.json);
        if (!s) Raise(s, report);
        return report;
      },
      py::arg("source"), py::arg("rig"), py::arg("cfg"), py::arg("threshold") = 5.0, py::arg("target_up") = "auto",
      py::arg("source_pose") = "rest", py::arg("classic") = false,
      "checks a cfg (a Cfg or a path): the dict `bvhfit check --json` prints (with the command's exit_code)");
}

}  // namespace

PYBIND11_MODULE(bvhfit, m) {
  m.doc() = "bvhfit: retarget BVH motion capture onto character rigs (the bvhfit CLI as a library)";
  m.attr("__version__") = api::Version();
  BindErrors(m);
  BindInputs(m);
  BindMapping(m);
  BindCfg(m);
  BindSolve(m);
  BindApply(m);
  BindWrite(m);
  BindCheck(m);
}
