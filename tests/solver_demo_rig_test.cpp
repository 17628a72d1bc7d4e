// The demo rig the project ships (datasets/demo_rig.gltf, from `bvhfit-gen rig`): what
// the issue promises about it, checked on the file itself.
#include <sys/wait.h>

#include <cstdio>

#include "src/rig.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

TEST(DemoRig, IsAnAPoseHumanoidWithNonAlignedAxes) {
  Rig rig;
  ASSERT_TRUE(LoadRig(testing::SourcePath("datasets/demo_rig.gltf"), RigLoadOptions{}, &rig).ok());
  EXPECT_EQ(rig.skeleton.size(), 25);
  for (const char* name : {"pelvis", "spine_01", "thigh_l", "calf_l", "upperarm_l", "lowerarm_r", "head"}) {
    EXPECT_GE(rig.skeleton.Find(name), 0) << name;
  }
  // Non-aligned local axes: every joint below the root has a rest rotation far from identity.
  const std::vector<Transform> world = RestWorld(rig.skeleton);
  int aligned = 0;
  for (int i = 1; i < rig.skeleton.size(); ++i) aligned += AngleBetween(world[i].rotation, Quat::Identity()) < 0.1;
  EXPECT_EQ(aligned, 0);
  // A-pose: upper arm to elbow about 45 degrees below the horizontal (Y up).
  for (const char* side : {"_l", "_r"}) {
    const Vec3 arm = world[rig.skeleton.Find(std::string("lowerarm") + side)].translation -
                     world[rig.skeleton.Find(std::string("upperarm") + side)].translation;
    EXPECT_NEAR(RadToDeg(std::asin(arm.normalized().y())), -45.0, 1.0) << side;
  }
}

TEST(DemoRig, PassesTheGltfValidator) {
  std::string modules;
  for (const std::string& dir : {std::string(BVHFIT_BINARY_DIR) + "/node_modules-gltf/node_modules",
                                 testing::SourcePath("build/node_modules-gltf/node_modules")}) {
    if (testing::FileExists(dir + "/gltf-validator/package.json")) modules = dir;
  }
  ASSERT_FALSE(modules.empty()) << "gltf-validator is missing: run tools/setup.sh";
  const std::string command = "node '" + testing::SourcePath("tools/gltf_validate.js") + "' '" +
                              testing::SourcePath("datasets/demo_rig.gltf") + "' --modules '" + modules + "' 2>&1";
  std::FILE* p = ::popen(command.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int status = ::pclose(p);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << out;
  EXPECT_NE(out.find("errors=0"), std::string::npos) << out;
}

}  // namespace
}  // namespace bvhfit
