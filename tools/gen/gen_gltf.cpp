#include "tools/gen/gen_gltf.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "src/io.h"

namespace bvhfit::gen {

void JointLayout::Add(const std::string& name, int parent, const Vec3& position, const Quat& rotation) {
  names.push_back(name);
  parents.push_back(parent);
  world_position.push_back(position);
  world_rotation.push_back(rotation);
}

tinygltf::Model NewModel(const std::string& generator) {
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = generator;
  model.buffers.emplace_back();
  return model;
}

void AddJointNodes(const JointLayout& layout, tinygltf::Model* model) {
  for (int i = 0; i < layout.size(); ++i) {
    const int p = layout.parents[i];
    model->nodes.push_back(NodeFromWorld(layout.names[i], p < 0 ? Quat::Identity() : layout.world_rotation[p],
                                         p < 0 ? Vec3::Zero() : layout.world_position[p], layout.world_rotation[i],
                                         layout.world_position[i]));
  }
  for (int i = 0; i < layout.size(); ++i) {
    if (layout.parents[i] >= 0) model->nodes[layout.parents[i]].children.push_back(i);
  }
}

void AddDefaultScene(const std::string& name, const std::vector<int>& nodes, tinygltf::Model* model) {
  tinygltf::Scene scene;
  scene.name = name;
  scene.nodes = nodes;
  model->scenes.push_back(scene);
  model->defaultScene = static_cast<int>(model->scenes.size()) - 1;
}

Quat PseudoRandomRotation(std::mt19937& rng) {
  auto uniform = [&rng]() { return (rng() + 0.5) / 4294967296.0; };
  const double u1 = uniform(), u2 = uniform(), u3 = uniform();
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  return Quat(b * std::cos(2 * kPi * u3), a * std::sin(2 * kPi * u2), a * std::cos(2 * kPi * u2),
              b * std::sin(2 * kPi * u3))
      .normalized();
}

void SkinnedVertices::Add(const Vec3& p, int joint) {
  for (int k = 0; k < 3; ++k) positions.push_back(static_cast<float>(p[k]));
  lo = lo.cwiseMin(p.cast<float>().cast<double>());
  hi = hi.cwiseMax(p.cast<float>().cast<double>());
  joints.insert(joints.end(), {static_cast<std::uint16_t>(joint), 0, 0, 0});
  weights.insert(weights.end(), {1.0f, 0.0f, 0.0f, 0.0f});
}

tinygltf::Primitive SkinnedPrimitive(const SkinnedVertices& vertices, tinygltf::Model* model) {
  const size_t n = vertices.size();
  const Vec3& lo = vertices.lo;
  const Vec3& hi = vertices.hi;
  tinygltf::Primitive primitive;
  primitive.attributes["POSITION"] = AddAccessor(model, vertices.positions, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                                 TINYGLTF_TYPE_VEC3, n, TINYGLTF_TARGET_ARRAY_BUFFER,
                                                 {lo.x(), lo.y(), lo.z()}, {hi.x(), hi.y(), hi.z()});
  primitive.attributes["JOINTS_0"] = AddAccessor(model, vertices.joints, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                                                 TINYGLTF_TYPE_VEC4, n, TINYGLTF_TARGET_ARRAY_BUFFER);
  primitive.attributes["WEIGHTS_0"] = AddAccessor(model, vertices.weights, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                                  TINYGLTF_TYPE_VEC4, n, TINYGLTF_TARGET_ARRAY_BUFFER);
  primitive.mode = TINYGLTF_MODE_TRIANGLES;
  return primitive;
}

void AddSkin(const std::string& name, const JointLayout& layout, tinygltf::Model* model) {
  const int n = layout.size();
  std::vector<float> ibm;  // column-major, as glTF stores matrices
  for (int i = 0; i < n; ++i) {
    Eigen::Matrix4d world = Eigen::Matrix4d::Identity();
    world.block<3, 3>(0, 0) = layout.world_rotation[i].toRotationMatrix();
    world.block<3, 1>(0, 3) = layout.world_position[i];
    const Eigen::Matrix4d inverse = world.inverse();
    for (int col = 0; col < 4; ++col) {
      for (int row = 0; row < 4; ++row) ibm.push_back(static_cast<float>(inverse(row, col)));
    }
  }
  tinygltf::Skin skin;
  skin.name = name;
  skin.inverseBindMatrices =
      AddAccessor(model, ibm, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, static_cast<size_t>(n), 0);
  skin.skeleton = 0;
  for (int i = 0; i < n; ++i) skin.joints.push_back(i);
  model->skins.push_back(skin);
}

bool ParseOutputArgs(const Args& args, const char* generator, const char* usage, const std::vector<std::string>& flags,
                     std::string* out, std::vector<bool>* flags_given) {
  if (flags_given) flags_given->assign(flags.size(), false);
  for (size_t i = 0; i < args.size(); ++i) {
    if ((args[i] == "-o" || args[i] == "--output") && i + 1 < args.size()) {
      *out = args[++i];
      continue;
    }
    size_t f = 0;
    while (f < flags.size() && args[i] != flags[f]) ++f;
    if (f == flags.size()) {
      std::fprintf(stderr, "bvhfit-gen %s: unknown argument '%s' (usage: %s)\n", generator, args[i].c_str(), usage);
      return false;
    }
    if (flags_given) (*flags_given)[f] = true;
  }
  if (out->empty()) {
    std::fprintf(stderr, "usage: %s\n", usage);
    return false;
  }
  return true;
}

bool WriteModel(tinygltf::Model* model, bool binary, const std::string& out, const char* generator,
                const char* what) {
  tinygltf::TinyGLTF writer;
  std::ostringstream bytes;
  if (!writer.WriteGltfSceneToStream(model, bytes, /*prettyPrint=*/!binary, /*writeBinary=*/binary)) {
    std::fprintf(stderr, "bvhfit-gen %s: could not serialise the %s\n", generator, what);
    return false;
  }
  if (Status s = WriteFileAtomic(out, bytes.str()); !s) {
    std::fprintf(stderr, "bvhfit-gen %s: %s\n", generator, s.message().c_str());
    return false;
  }
  return true;
}

}  // namespace bvhfit::gen
